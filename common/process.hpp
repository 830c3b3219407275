#pragma once
// Process-level helpers both binaries use: a SIGINT/SIGTERM stop flag that
// interrupts blocking waits (no SA_RESTART), and the log level from config.

#include <string>

namespace vvs {

// Installs handlers for SIGINT and SIGTERM that set the stop flag.
void install_stop_signals();
// Async-signal-safe read of the flag; real-time safe.
bool stop_requested() noexcept;
// "trace" | "debug" | "info" | "warn" | "error"; logs go to stderr.
void set_log_level(const std::string& level);

}  // namespace vvs
