#include "host/server/host_config.hpp"

#include <numbers>

#include "common/config_reader.hpp"
#include "common/pose_config.hpp"
#include "common/units.hpp"
#include "host/calib/camera_to_base.hpp"
#include "host/capture/device_name.hpp"

namespace vvs::host {

namespace {

CameraConfig read_cameras(ConfigSection s) {
  CameraConfig c;
  const auto source = s.choice("source", {"sequence", "video", "shared_memory"});
  if (source == "sequence") {
    c.kind = CameraConfig::Kind::sequence;
    c.sequence = s.path("sequence");
  } else if (source == "video") {
    c.kind = CameraConfig::Kind::video;
    // Device numbers stay as written; files and patterns are relative to the config.
    const auto stream = [&](std::string_view key) {
      const std::string t = s.text(key);
      return capture::is_live_device(t) ? t : s.path(key).string();
    };
    c.left = stream("left");
    c.right = stream("right");
  } else {
    c.kind = CameraConfig::Kind::shared_memory;
    c.shared_memory = s.text("shared_memory");
  }
  // Keys only some sources use are refused for the others: never silently ignored.
  const auto only_for = [&](std::string_view key, bool used, std::string_view which) {
    if (!used && s.has(key)) s.fail(key, "applies to " + std::string(which) + " only");
  };
  const bool video = c.kind == CameraConfig::Kind::video;
  const bool sequence = c.kind == CameraConfig::Kind::sequence;
  only_for("fps", video, "source: video (a sequence has its own rate)");
  only_for("realtime", c.kind != CameraConfig::Kind::shared_memory, "recorded sources");
  only_for("max_skew_ms", video, "source: video (live devices)");
  only_for("first_frame", sequence, "source: sequence");
  only_for("frames", sequence, "source: sequence");
  c.fps = s.number("fps", 0.1, 1000.0, 25.0);
  c.realtime = s.boolean("realtime", true);
  c.max_skew_s = s.number("max_skew_ms", 0.0, 1000.0, 5.0) * 1e-3;
  c.timeout_s = s.number("timeout_ms", 10.0, 60'000.0, 1000.0) * 1e-3;
  c.first = static_cast<int>(s.integer("first_frame", 0, 10'000'000, 0));
  c.frames = static_cast<int>(s.integer("frames", 0, 10'000'000, 0));
  return c;
}

PartConfig read_part(ConfigSection s, bool may_start_at_hand, bool has_truth) {
  PartConfig p;
  p.description = s.path("description");
  const auto initial = s.choice("initial", {"pose", "base_pose", "sequence_truth", "hand"});
  if (initial == "base_pose") {
    p.initial = PartConfig::Initial::base_pose;
    p.base_T_part = read_pose_mm_deg(s, 10'000.0);
  } else if (initial == "pose") {
    p.initial = PartConfig::Initial::pose;
    p.left_T_part = read_pose_mm_deg(s, 10'000.0);
    if (p.left_T_part.translation().z() <= 0)
      s.fail("position_mm", "must be in front of the camera (z > 0)");
  } else if (initial == "sequence_truth") {
    if (!has_truth) s.fail("initial", "sequence_truth needs cameras.source: sequence");
    p.initial = PartConfig::Initial::sequence_truth;
  } else {
    if (!may_start_at_hand)
      s.fail("initial", "only ObjectM (held by the hand) can start at the hand");
    p.initial = PartConfig::Initial::hand;
  }
  return p;
}

PbvsConfig read_pbvs(ConfigSection root) {
  PbvsConfig p;
  auto s = root.section("pbvs");
  p.law.gain = s.number("gain", 0.001, 1.0);
  p.law.fine_gain = s.number("fine_gain", 0.0, 1.0, 0.0);
  if (p.law.fine_gain > p.law.gain)
    s.fail("fine_gain", "must not exceed gain (it is the gain at the goal, gain the one away)");
  p.law.fine_m = s.number("fine_mm", 0.001, 100.0, 1.0) * 1e-3;
  p.law.fine_rad = s.number("fine_deg", 0.001, 30.0, 0.5) * vvs::kRadPerDeg;
  p.law.orientation = s.choice("orientation_error", {"so3", "paper"}, "so3") == "paper"
                          ? pbvs::OrientationError::paper
                          : pbvs::OrientationError::so3;
  p.taught_pose = s.path("taught_pose");
  p.hand_T_m = read_pose_mm_deg(s.section("hand_T_m"), 2000.0);
  // Inline, or the file `vvs-calibrate hand-eye` writes; exactly one.
  if (root.has("camera_to_base") == root.has("camera_to_base_file"))
    root.fail("camera_to_base",
              "give exactly one of camera_to_base (a pose) and camera_to_base_file");
  if (root.has("camera_to_base_file")) {
    p.base_T_left = calib::load_camera_to_base(root.path("camera_to_base_file"));
  } else {
    p.base_T_left = read_pose_mm_deg(root.section("camera_to_base"), 10'000.0);
  }
  // R_L of (1)-(2) maps base-frame vectors into Σ_L.
  p.law.base_to_left = p.base_T_left.linear().transpose();
  p.max_step_m = s.number("max_step_mm", 0.001, 100.0, 5.0) * 1e-3;
  p.max_step_rad = s.number("max_step_deg", 0.001, 30.0, 1.0) * vvs::kRadPerDeg;
  p.max_position_std_m = s.number("max_position_std_mm", 0.0001, 100.0, 1.0) * 1e-3;
  p.max_rotation_std_rad = s.number("max_rotation_std_deg", 0.0001, 30.0, 0.5) * vvs::kRadPerDeg;
  p.settle_m = s.number("settle_mm", 0.0, 100.0, 0.1) * 1e-3;
  p.settle_rad = s.number("settle_deg", 0.0, 30.0, 0.05) * vvs::kRadPerDeg;
  p.cycle_window = static_cast<int>(s.integer("cycle_window", 1, 1000, 10));
  // The controller's ranges and defaults (control.min/max_image_cycle_ms).
  p.min_image_cycle_s = s.number("min_image_cycle_ms", 0.1, 1000.0, 1.0) * 1e-3;
  p.max_image_cycle_s = s.number("max_image_cycle_ms", 1.0, 5000.0, 200.0) * 1e-3;
  if (p.min_image_cycle_s >= p.max_image_cycle_s)
    s.fail("min_image_cycle_ms", "must be below pbvs.max_image_cycle_ms");
  p.max_hand_disagreement_m = s.number("max_hand_disagreement_mm", 0.0, 1000.0, 5.0) * 1e-3;
  p.feed_forward_tau_s = s.number("feed_forward_tau_ms", 0.0, 10'000.0, 0.0) * 1e-3;
  p.feed_forward_min_m_s = s.number("feed_forward_min_mm_s", 0.0, 1000.0, 1.0) * 1e-3;
  p.feed_forward_min_rad_s = s.number("feed_forward_min_deg_s", 0.0, 360.0, 0.5) * vvs::kRadPerDeg;
  return p;
}

OverlayConfig read_overlay(ConfigSection s) {
  OverlayConfig o;
  const auto mode = s.choice("mode", {"off", "auto", "window", "images", "video"});
  using M = OverlayConfig::Mode;
  o.mode = mode == "off"      ? M::off
           : mode == "auto"   ? M::automatic
           : mode == "window" ? M::window
           : mode == "images" ? M::images
                              : M::video;
  if (o.mode == M::images || o.mode == M::video || (o.mode == M::automatic && s.has("path")))
    o.path = s.path("path");
  if (o.mode == M::automatic && o.path.empty())
    s.fail("path", "auto needs a path for when there is no display");
  o.every = static_cast<int>(s.integer("every", 1, 10'000, 1));
  return o;
}

VisionConfig read_vision(ConfigSection root) {
  VisionConfig v;
  v.calibration = root.path("calibration");
  v.cameras = read_cameras(root.section("cameras"));
  const bool has_truth = v.cameras.kind == CameraConfig::Kind::sequence;
  auto parts = root.section("parts");
  v.m = read_part(parts.section("M"), true, has_truth);
  v.f = read_part(parts.section("F"), false, has_truth);
  if (auto e = root.optional_section("estimator"))
    v.estimator = estimate::read_estimator_config(*e);
  v.pbvs = read_pbvs(root);
  if (auto o = root.optional_section("overlay")) v.overlay = read_overlay(*o);
  if (auto t = root.optional_section("telemetry")) {
    if (t->has("frames_csv")) v.frames_csv = t->path("frames_csv");
    if (t->has("controller_csv")) v.controller_csv = t->path("controller_csv");
  }
  v.egl_platform = root.choice("egl_platform", {"auto", "device", "surfaceless"}, "auto");
  return v;
}

}  // namespace

HostConfig load_host_config(const std::filesystem::path& file) {
  auto doc = ConfigFile::load(file);
  auto root = doc.root();
  HostConfig c;
  c.link = proto::read_link_config(root.section("link"));
  if (auto s = root.optional_section("test_stream")) {
    TestStreamConfig t;
    t.commands = static_cast<int>(s->integer("commands", 1, 1'000'000));
    t.cycle_s = s->number("cycle_ms", 1.0, 1000.0) * 1e-3;
    t.jitter = s->number("jitter_percent", 0.0, 90.0) / 100.0;
    const auto mm = s->numbers<3>("step_mm", -10.0, 10.0);
    const auto deg = s->numbers<3>("step_deg", -5.0, 5.0);
    for (int i = 0; i < 3; ++i) {
      t.step_m[i] = mm[i] * 1e-3;
      t.step_rad[i] = deg[i] * std::numbers::pi / 180.0;
    }
    t.ack_timeout_s = s->number("ack_timeout_ms", 10.0, 60'000.0, 2000.0) * 1e-3;
    c.test_stream = t;
  }
  // The camera pipeline's keys are all or nothing: `cameras:` opens it.
  if (root.has("cameras")) c.vision = read_vision(root);
  c.log_level = root.choice("log_level", {"trace", "debug", "info", "warn", "error"}, "info");
  doc.finish();
  return c;
}

}  // namespace vvs::host
