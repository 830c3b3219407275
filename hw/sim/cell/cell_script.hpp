#pragma once
// Faults and events the cell simulator plays at given times (a YAML file):
//   events:
//     - {at_s: 2.0, drive_fault: {joint: 5, code: "0x7305"}}   # EMCY from that drive
//     - {at_s: 2.5, drive_silent: {joint: 3}}                  # the drive stops talking
//     - {at_s: 3.0, camera_dropout_ms: 800}                    # no frames (writer alive)
//     - {at_s: 4.0, occlusion_ms: 1000}                        # a bar in front of ObjectM
//     - {at_s: 5.0, object_f_motion: leave-view}               # ObjectF's path from then on
// Times count from the first camera frame. Bus faults (bus-off, frame loss) are
// the bus's: inject them into fakecan-hub with fakecan-fault.
// Parsing is set-up (throws ConfigError naming the file and event); due() is
// called by one thread per list and allocates nothing.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace vvs::cell {

struct CellEvent {
  enum class Kind { drive_fault, drive_silent, camera_dropout, occlusion, object_f_motion };
  Kind kind = Kind::drive_fault;
  double at_s = 0;
  int joint = 0;           // 0-based (drive events)
  std::uint16_t code = 0;  // drive_fault: the CiA 402 error code
  double duration_s = 0;   // camera_dropout, occlusion
  std::string motion;      // object_f_motion
  bool done = false;
};

// Split by the thread that plays them, each sorted by time.
struct CellScript {
  std::vector<CellEvent> drive;   // drive_fault, drive_silent: the drive loop
  std::vector<CellEvent> camera;  // the rest: the camera loop
};

CellScript load_cell_script(const std::filesystem::path& file);

// The next event of `events` due at time t (marked done), or null.
CellEvent* next_due(std::vector<CellEvent>& events, double t_s);

}  // namespace vvs::cell
