#pragma once
// One-line "rejected=N reason=count ..." text of a receiver's counters, for the
// summaries both binaries print on exit.

#include <string>

#include "proto/secure_channel.hpp"

namespace vvs::proto {

inline std::string reject_summary(const SecureReceiver& rx) {
  std::string s = "rejected=" + std::to_string(rx.rejected_total());
  for (std::size_t i = 1; i < kVerdictCount; ++i) {
    const auto v = static_cast<Verdict>(i);
    s += " " + std::string(to_string(v)) + "=" + std::to_string(rx.count(v));
  }
  return s;
}

}  // namespace vvs::proto
