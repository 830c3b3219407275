// libFuzzer target for the receive path of the link: datagram decoding, MAC,
// replay guard, protobuf parsing and servo-command validation. Any crash,
// sanitizer report or accepted forgery is a bug.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "controller/command_check.hpp"
#include "fuzz/fuzz_key.hpp"
#include "proto/secure_channel.hpp"

namespace {

using vvs::proto::PeerRole;
using vvs::proto::SecureReceiver;
using vvs::proto::Verdict;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const auto& key = vvs::fuzz::fuzz_key();
  // Long-lived, as in the controller, so sequences of inputs reach replay states.
  static SecureReceiver persistent(key, PeerRole::host, 1400);
  vvs::v1::Envelope out;
  const std::span<const std::uint8_t> rest(data + 1, size - 1);

  if ((data[0] & 1) == 0) {
    SecureReceiver fresh(key, PeerRole::host, 1400);
    // Raw bytes can only be accepted if they carry a valid MAC, i.e. were made
    // with the key (the seeds); whatever is accepted must be a whole message.
    const auto r = fresh.accept(rest, out);
    if (r.verdict == Verdict::ok && out.body_case() == vvs::v1::Envelope::BODY_NOT_SET)
      std::abort();
    if (r.verdict != Verdict::ok && out.body_case() != vvs::v1::Envelope::BODY_NOT_SET)
      std::abort();
    persistent.accept(rest, out);
  } else {
    vvs::proto::DatagramHeader h;
    h.key_id = key.id();
    h.session_id = vvs::proto::make_session_id(1000 + (data[0] >> 1), 7);
    h.sequence = size;
    std::vector<std::uint8_t> sealed(vvs::proto::kOverheadBytes + rest.size());
    if (vvs::proto::seal(key, h, rest, sealed) == 0) return 0;
    persistent.accept(sealed, out);
  }
  // The controller's clock comes from the input too, so extreme differences are reached.
  std::int64_t now_ns = 0;
  std::memcpy(&now_ns, data + size - std::min<std::size_t>(size, sizeof now_ns),
              std::min<std::size_t>(size, sizeof now_ns));
  if (out.has_command()) {
    const auto check = vvs::controller::check_command(out.command(), {}, now_ns,
                                                      now_ns < 0 ? now_ns : now_ns - 1'000'000'000);
    if (check.ok() && !std::isfinite(out.command().delta_position_m().x())) std::abort();
  }
  return 0;
}
