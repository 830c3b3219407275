#pragma once
// Validation of one authenticated ServoCommand against the controller's limits,
// before anything moves. A refused command changes nothing; the reason goes to
// telemetry. Allocates only for the reason text: network thread, not the tick.

#include <string>

#include "controller/controller_config.hpp"
#include "proto/vvs.pb.h"

namespace vvs::controller {

struct CommandCheck {
  vvs::v1::FaultCode code = vvs::v1::FAULT_CODE_UNSPECIFIED;  // UNSPECIFIED: accepted
  std::string reason;
  bool ok() const { return code == vvs::v1::FAULT_CODE_UNSPECIFIED; }
};

// `now_ns`: the controller's wall clock (CLOCK_REALTIME), compared with send_time_ns.
// `started_ns`: when this controller started; a command sent before that cannot be
// meant for it (a replay recorded before a restart), whatever its age.
CommandCheck check_command(const vvs::v1::ServoCommand& command, const CommandLimits& limits,
                           std::int64_t now_ns, std::int64_t started_ns);

}  // namespace vvs::controller
