#include "hw/canopen/sdo_client.hpp"

#include <algorithm>
#include <cstdio>
#include <optional>

#include "hw/canopen/canopen.hpp"

namespace vvs::canopen {
namespace {

struct Failure {
  std::uint32_t abort_code;
  std::string what;
};

std::string where(std::uint8_t node, bool upload, std::uint16_t index, std::uint8_t sub) {
  char b[64];
  std::snprintf(b, sizeof b, "node %u: SDO %s 0x%04X:%02X", node, upload ? "read" : "write", index,
                sub);
  return b;
}

can::CanFrame request(std::uint8_t node, std::uint8_t cmd, std::uint16_t index, std::uint8_t sub) {
  auto f = make_frame(kSdoRxBase + node, 8);
  f.data[0] = cmd;
  put_u16(&f.data[1], index);
  f.data[3] = sub;
  return f;
}

}  // namespace

void SdoClient::send(const can::CanFrame& f, std::uint8_t node) {
  const auto s = bus_.send(f);
  if (s != can::SendStatus::ok) {
    throw SdoError("node " + std::to_string(node) + ": SDO request not sent on " + bus_.name() +
                       (s == can::SendStatus::bus_off        ? " (bus-off)"
                        : s == can::SendStatus::disconnected ? " (bus disconnected)"
                                                             : " (send queue full)"),
                   0);
  }
}

bool SdoClient::exchange(std::uint8_t node, const can::CanFrame& req, can::CanFrame& reply) {
  // An answer still queued is a late one to a request that timed out: it must
  // not be taken for this request's answer.
  can::CanFrame f;
  while (bus_.receive(f)) {
    if (!is_answer(f, node) && other_) other_(f);
  }
  send(req, node);
  const bool segment =
      (req.data[0] >> 5) == kSdoCcsUploadSegment || (req.data[0] >> 5) == kSdoCcsDownloadSegment;
  const std::int64_t deadline = clock_.now_ns() + o_.timeout_ns;
  for (;;) {
    while (bus_.receive(f)) {
      if (!is_answer(f, node)) {
        if (other_) other_(f);
        continue;
      }
      // Initiate answers and aborts name the object: anything naming another
      // one is stale (segment answers carry data where the object would be).
      const bool names_object = !segment || (f.data[0] >> 5) == kSdoCsAbort;
      if (names_object && (get_u16(&f.data[1]) != transfer_index_ || f.data[3] != transfer_sub_))
        continue;
      reply = f;
      return true;
    }
    const std::int64_t now = clock_.now_ns();
    if (now >= deadline) return false;
    clock_.sleep_until(std::min(deadline, now + o_.poll_ns));
  }
}

void SdoClient::transfer(std::uint8_t node, std::uint16_t index, std::uint8_t sub, bool up,
                         const std::vector<std::uint8_t>& out, std::vector<std::uint8_t>& in) {
  const std::string at = where(node, up, index, sub);
  transfer_index_ = index;
  transfer_sub_ = sub;
  for (int attempt = 0;; ++attempt) {
    in.clear();
    std::optional<Failure> failure;
    can::CanFrame r;
    auto ask = [&](const can::CanFrame& req) {
      if (exchange(node, req, r)) {
        if (r.data[0] >> 5 == kSdoCsAbort) {
          failure = Failure{get_u32(&r.data[4]), ""};
          return false;
        }
        return true;
      }
      failure = Failure{0, "no answer within " + std::to_string(o_.timeout_ns / 1'000'000) + " ms"};
      // Tell the server this transfer is over before a retry starts a new one.
      auto abort = request(node, kSdoCsAbort << 5, index, sub);
      put_u32(&abort.data[4], kAbortTimeout);
      (void)bus_.send(abort);
      return false;
    };
    auto protocol_error = [&](const char* what) {
      auto abort = request(node, kSdoCsAbort << 5, index, sub);
      put_u32(&abort.data[4], kAbortCommand);
      (void)bus_.send(abort);
      throw SdoError(at + ": " + what, kAbortCommand);
    };
    if (up) {
      if (ask(request(node, kSdoCcsInitUpload << 5, index, sub))) {
        const std::uint8_t c = r.data[0];
        if (c >> 5 != kSdoScsInitUpload || get_u16(&r.data[1]) != index || r.data[3] != sub)
          protocol_error("unexpected answer to the upload request");
        if (c & 0x02) {  // expedited
          const std::size_t n = (c & 0x01) ? 4u - ((c >> 2) & 0x3u) : 4u;
          in.assign(r.data.begin() + 4, r.data.begin() + 4 + static_cast<long>(n));
        } else {
          const std::uint32_t size = (c & 0x01) ? get_u32(&r.data[4]) : 0;
          std::uint8_t toggle = 0;
          for (;;) {
            if (!ask(request(node, static_cast<std::uint8_t>(kSdoCcsUploadSegment << 5 | toggle), 0,
                             0)))
              break;
            const std::uint8_t s = r.data[0];
            if (s >> 5 != kSdoScsUploadSegment) protocol_error("unexpected segment answer");
            if ((s & 0x10) != toggle) protocol_error("toggle bit not alternated");
            const std::size_t n = 7u - ((s >> 1) & 0x7u);
            in.insert(in.end(), r.data.begin() + 1, r.data.begin() + 1 + static_cast<long>(n));
            if (in.size() > 4096) protocol_error("segmented upload longer than 4096 bytes");
            if (s & 0x01) break;  // last segment
            toggle ^= 0x10;
          }
          if (!failure && size != 0 && in.size() != size)
            protocol_error("segmented upload length differs from the announced size");
        }
      }
    } else if (out.size() <= 4) {
      auto req = request(
          node, static_cast<std::uint8_t>(kSdoCcsInitDownload << 5 | (4 - out.size()) << 2 | 0x03),
          index, sub);
      std::copy(out.begin(), out.end(), req.data.begin() + 4);
      if (ask(req) && (r.data[0] >> 5 != kSdoScsInitDownload || get_u16(&r.data[1]) != index ||
                       r.data[3] != sub))
        protocol_error("unexpected answer to the download request");
    } else {
      auto req = request(node, kSdoCcsInitDownload << 5 | 0x01, index, sub);
      put_u32(&req.data[4], static_cast<std::uint32_t>(out.size()));
      if (ask(req)) {
        if (r.data[0] >> 5 != kSdoScsInitDownload) protocol_error("unexpected answer");
        std::uint8_t toggle = 0;
        for (std::size_t at_byte = 0; at_byte < out.size() && !failure;) {
          const std::size_t n = std::min<std::size_t>(7, out.size() - at_byte);
          const bool last = at_byte + n == out.size();
          auto seg = make_frame(kSdoRxBase + node, 8);
          seg.data[0] = static_cast<std::uint8_t>(kSdoCcsDownloadSegment << 5 | toggle |
                                                  (7 - n) << 1 | (last ? 1 : 0));
          std::copy_n(out.begin() + static_cast<long>(at_byte), n, seg.data.begin() + 1);
          if (!ask(seg)) break;
          if (r.data[0] >> 5 != kSdoScsDownloadSegment || (r.data[0] & 0x10) != toggle)
            protocol_error("unexpected segment acknowledgement");
          at_byte += n;
          toggle ^= 0x10;
        }
      }
    }
    if (!failure) return;
    char code[16];
    std::snprintf(code, sizeof code, "0x%08X", failure->abort_code);
    if (failure->abort_code != 0)
      throw SdoError(at + " aborted: " + code + " " + sdo_abort_text(failure->abort_code),
                     failure->abort_code);
    if (attempt >= o_.retries)
      throw SdoError(at + ": " + failure->what + " (" + std::to_string(o_.retries) + " retries)",
                     0);
  }
}

void SdoClient::download(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                         const std::vector<std::uint8_t>& data) {
  std::vector<std::uint8_t> unused;
  transfer(node, index, sub, false, data, unused);
}

std::vector<std::uint8_t> SdoClient::upload(std::uint8_t node, std::uint16_t index,
                                            std::uint8_t sub) {
  std::vector<std::uint8_t> in;
  transfer(node, index, sub, true, {}, in);
  return in;
}

void SdoClient::write_u16(std::uint8_t node, std::uint16_t i, std::uint8_t s, std::uint16_t v) {
  download(node, i, s, {static_cast<std::uint8_t>(v), static_cast<std::uint8_t>(v >> 8)});
}

void SdoClient::write_u32(std::uint8_t node, std::uint16_t i, std::uint8_t s, std::uint32_t v) {
  std::vector<std::uint8_t> b(4);
  put_u32(b.data(), v);
  download(node, i, s, b);
}

std::uint32_t SdoClient::read_u32(std::uint8_t node, std::uint16_t i, std::uint8_t s) {
  const auto b = upload(node, i, s);
  if (b.empty() || b.size() > 4)
    throw SdoError(
        where(node, true, i, s) + ": expected 1 to 4 bytes, got " + std::to_string(b.size()),
        kAbortLength);
  std::uint32_t v = 0;
  for (std::size_t k = 0; k < b.size(); ++k) v |= std::uint32_t{b[k]} << (8 * k);
  return v;
}

std::string SdoClient::read_string(std::uint8_t node, std::uint16_t i, std::uint8_t s) {
  const auto b = upload(node, i, s);
  return std::string(b.begin(), std::find(b.begin(), b.end(), std::uint8_t{0}));
}

}  // namespace vvs::canopen
