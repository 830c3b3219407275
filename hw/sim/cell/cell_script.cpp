#include "hw/sim/cell/cell_script.hpp"

#include <algorithm>
#include <cstdlib>

#include "common/config_reader.hpp"
#include "host/synth/motion.hpp"

namespace vvs::cell {

CellScript load_cell_script(const std::filesystem::path& file) {
  auto doc = ConfigFile::load(file);
  auto root = doc.root();
  CellScript script;
  std::vector<std::pair<ConfigSection, int>> kinds_of;  // checked after unknown keys
  for (auto e : root.sections("events", 0, 1000)) {
    CellEvent ev;
    ev.at_s = e.number("at_s", 0.0, 86'400.0);
    int kinds = 0;
    if (auto d = e.optional_section("drive_fault")) {
      ++kinds;
      ev.kind = CellEvent::Kind::drive_fault;
      ev.joint = static_cast<int>(d->integer("joint", 1, 7)) - 1;
      const std::string code = d->text("code");
      char* end = nullptr;
      const unsigned long v = std::strtoul(code.c_str(), &end, 16);
      if (code.rfind("0x", 0) != 0 || *end != '\0' || v == 0 || v > 0xffff)
        d->fail("code",
                "expected a CiA 402 error code as hex, \"0x0001\" to \"0xffff\", got " + code);
      ev.code = static_cast<std::uint16_t>(v);
    }
    if (auto d = e.optional_section("drive_silent")) {
      ++kinds;
      ev.kind = CellEvent::Kind::drive_silent;
      ev.joint = static_cast<int>(d->integer("joint", 1, 7)) - 1;
    }
    if (e.has("camera_dropout_ms")) {
      ++kinds;
      ev.kind = CellEvent::Kind::camera_dropout;
      ev.duration_s = e.number("camera_dropout_ms", 1.0, 600'000.0) * 1e-3;
    }
    if (e.has("occlusion_ms")) {
      ++kinds;
      ev.kind = CellEvent::Kind::occlusion;
      ev.duration_s = e.number("occlusion_ms", 1.0, 600'000.0) * 1e-3;
    }
    if (e.has("object_f_motion")) {
      ++kinds;
      ev.kind = CellEvent::Kind::object_f_motion;
      ev.motion = e.text("object_f_motion");
      try {
        synth::motion_duration(ev.motion);
      } catch (const std::invalid_argument& x) {
        e.fail("object_f_motion", x.what());
      }
    }
    kinds_of.emplace_back(e, kinds);
    const bool drive =
        ev.kind == CellEvent::Kind::drive_fault || ev.kind == CellEvent::Kind::drive_silent;
    (drive ? script.drive : script.camera).push_back(ev);
  }
  doc.finish();
  for (auto& [e, kinds] : kinds_of)
    if (kinds != 1)
      e.fail("at_s",
             "each event is exactly one of drive_fault, drive_silent, camera_dropout_ms, "
             "occlusion_ms, object_f_motion");
  for (auto* list : {&script.drive, &script.camera})
    std::stable_sort(list->begin(), list->end(),
                     [](const CellEvent& a, const CellEvent& b) { return a.at_s < b.at_s; });
  return script;
}

CellEvent* next_due(std::vector<CellEvent>& events, double t_s) {
  for (auto& e : events) {
    if (e.done) continue;
    if (e.at_s > t_s) return nullptr;
    e.done = true;
    return &e;
  }
  return nullptr;
}

}  // namespace vvs::cell
