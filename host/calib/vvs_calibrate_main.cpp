// vvs-calibrate: stereo and camera-to-base (eye-to-hand) calibration from board
// images (docs/calibration.md).
//   vvs-calibrate stereo --board chessboard:9x6:25 --pairs /data/rig --out rig.yaml
//   vvs-calibrate hand-eye --board chessboard:9x6:25 --rig rig.yaml
//                 --poses /data/he/poses.csv --images /data/he --out camera_to_base.yaml
//   vvs-calibrate synth --board chessboard:9x6:25 --rig hw/models/cameras/paper-stereo.yaml
//                 --k1 -0.1 --out /tmp/calib-demo     (images with known ground truth)
//   vvs-calibrate print --board charuco:8x6:30:18:DICT_4X4_50 --out board.png
// Prints each view's reprojection errors and the overall RMS. Refusals (too few
// views, mixed image sizes, degenerate robot motion, broken files) exit with 2
// and say what to fix; a view without the board is skipped with a warning.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>

#include "common/units.hpp"
#include "host/calib/board.hpp"
#include "host/calib/board_renderer.hpp"
#include "host/calib/calib_error.hpp"
#include "host/calib/camera_to_base.hpp"
#include "host/calib/hand_eye.hpp"
#include "host/calib/robot_poses.hpp"
#include "host/calib/stereo_calibrate.hpp"
#include "host/calib/synthetic_views.hpp"
#include "host/calib/view_files.hpp"

namespace {

namespace calib = vvs::calib;
namespace fs = std::filesystem;

void print_warnings(std::vector<std::string>& warnings) {
  for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  warnings.clear();
}

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char s[32];
  std::strftime(s, sizeof s, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return s;
}

std::string camera_text(const vvs::camera::Intrinsics& c) {
  char s[256];
  std::snprintf(s, sizeof s, "fx %.3f fy %.3f cx %.3f cy %.3f px; k1 %.5f k2 %.5f p1 %.6f p2 %.6f",
                c.fx, c.fy, c.cx, c.cy, c.distortion.at(0), c.distortion.at(1), c.distortion.at(2),
                c.distortion.at(3));
  return s;
}

// Roll, pitch, yaw in degrees, R = Rz(yaw)·Ry(pitch)·Rx(roll) (the convention of
// pbvs::from_rpy, which the vision server's config uses).
Eigen::Vector3d rpy_deg(const Eigen::Matrix3d& r) {
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  return Eigen::Vector3d(std::atan2(r(2, 1), r(2, 2)), pitch, std::atan2(r(1, 0), r(0, 0))) *
         vvs::kDegPerRad;
}

// Translation in mm and roll, pitch, yaw in degrees.
std::string pose_text(const Eigen::Isometry3d& x) {
  const Eigen::Vector3d t = x.translation() * 1e3, a = rpy_deg(x.linear());
  char s[200];
  std::snprintf(s, sizeof s, "[%.2f, %.2f, %.2f] mm, roll %.3f pitch %.3f yaw %.3f deg", t.x(),
                t.y(), t.z(), a.x(), a.y(), a.z());
  return s;
}

// The vision server's config line for the camera-to-base pose (bringup/config).
std::string config_line(const Eigen::Isometry3d& base_T_camL) {
  const Eigen::Vector3d t = base_T_camL.translation() * 1e3, a = rpy_deg(base_T_camL.linear());
  char s[200];
  std::snprintf(s, sizeof s,
                "camera_to_base: {position_mm: [%.3f, %.3f, %.3f], rpy_deg: [%.4f, %.4f, %.4f]}",
                t.x(), t.y(), t.z(), a.x(), a.y(), a.z());
  return s;
}

int run_stereo(const std::string& spec, const fs::path& pairs_dir, const fs::path& out,
               const calib::StereoOptions& options) {
  const calib::Board board = calib::parse_board(spec);
  std::vector<std::string> warnings;
  const auto pairs = calib::list_stereo_pairs(pairs_dir, warnings);
  print_warnings(warnings);
  std::printf("vvs-calibrate stereo: %zu pairs in %s, board %s (%d corners)\n", pairs.size(),
              pairs_dir.c_str(), spec.c_str(), board.corner_count());
  cv::Size size;
  const auto views = calib::detect_stereo_views(board, pairs, size, warnings);
  print_warnings(warnings);
  const calib::StereoResult r = calib::calibrate_stereo(board, views, size, options);
  std::printf("%-24s %7s %9s %9s\n", "view", "corners", "left_px", "right_px");
  for (const auto& v : r.views)
    std::printf("%-24s %7d %9.3f %9.3f\n", v.name.c_str(), v.points, v.left_rms_px, v.right_rms_px);
  const auto& c = r.calibration;
  std::printf("left camera:  %s (alone: %d views, RMS %.3f px)\n", camera_text(c.left).c_str(),
              r.left_views, r.left_rms_px);
  std::printf("right camera: %s (alone: %d views, RMS %.3f px)\n", camera_text(c.right).c_str(),
              r.right_views, r.right_rms_px);
  std::printf("right_T_left: %s; baseline %.2f mm\n", pose_text(c.right_T_left).c_str(),
              c.baseline_m() * 1e3);
  std::printf("stereo: %zu pairs, RMS %.3f px over both cameras\n", r.views.size(),
              r.stereo_rms_px);
  char summary[200];
  std::snprintf(summary, sizeof summary,
                "%zu pairs of %s; RMS %.4f px (stereo), %.4f / %.4f px (left / right alone)",
                r.views.size(), spec.c_str(), r.stereo_rms_px, r.left_rms_px, r.right_rms_px);
  calib::save_stereo_calibration(
      out, c, {"vvs-calibrate stereo, " + utc_now() + ": T in mm, p_R = R p_L + T", summary});
  std::printf("wrote %s\n", out.c_str());
  return 0;
}

int run_hand_eye(const std::string& spec, const fs::path& rig_file, const fs::path& poses_file,
                 const fs::path& images, const fs::path& out, const calib::HandEyeOptions& o) {
  const calib::Board board = calib::parse_board(spec);
  const auto rig = vvs::camera::load_stereo_calibration(rig_file);
  const auto poses = calib::load_robot_poses(poses_file);
  std::printf("vvs-calibrate hand-eye: %zu robot poses in %s, board %s\n", poses.size(),
              poses_file.c_str(), spec.c_str());
  // The motion is checked before any image is read: a degenerate set fails fast.
  std::vector<Eigen::Isometry3d> motion;
  for (const auto& p : poses) motion.push_back(p.base_T_hand);
  calib::check_hand_eye_motion(motion, o);
  std::vector<std::string> warnings;
  const auto views = calib::detect_hand_eye_views(
      board, poses, images, cv::Size(rig.left.width, rig.left.height), warnings);
  print_warnings(warnings);
  const calib::HandEyeResult r = calib::calibrate_hand_eye(board, rig.left, views, o);
  std::printf("%-24s %7s %8s %9s %8s %9s\n", "pose", "corners", "pnp_px", "chain_px", "loop_mm",
              "loop_deg");
  for (const auto& v : r.views)
    std::printf("%-24s %7d %8.3f %9.3f %8.3f %9.4f\n", v.name.c_str(), v.points, v.pnp_rms_px,
                v.rms_px, v.translation_mm, v.rotation_deg);
  std::printf("base_T_camL:  %s\n", pose_text(r.base_T_camL).c_str());
  std::printf("hand_T_board: %s\n", pose_text(r.hand_T_board).c_str());
  std::printf("hand-eye: %zu poses, RMS %.3f px through the chain; loop %.3f mm, %.4f deg RMS\n",
              r.views.size(), r.rms_px, r.translation_rms_mm, r.rotation_rms_deg);
  std::printf("for the vision server's config: %s\n", config_line(r.base_T_camL).c_str());
  if (r.rms_px > 1.0)
    std::fprintf(stderr,
                 "warning: the robot poses and the images disagree (%.2f px RMS): check the "
                 "CSV's units (mm), quaternion order (w, x, y, z), that each row names the image "
                 "taken there, and that the pose is of the frame the board is fixed to\n",
                 r.rms_px);
  calib::CameraToBase c;
  c.base_T_camL = r.base_T_camL;
  c.hand_T_board = r.hand_T_board;
  c.board = spec;
  c.views = static_cast<int>(r.views.size());
  c.reprojection_rms_px = r.rms_px;
  c.translation_rms_mm = r.translation_rms_mm;
  c.rotation_rms_deg = r.rotation_rms_deg;
  c.calibrated_at = utc_now();
  calib::save_camera_to_base(out, c);
  std::printf("wrote %s\n", out.c_str());
  return 0;
}

void write_png(const fs::path& file, const cv::Mat& img) {
  if (!cv::imwrite(file.string(), img)) throw calib::CalibError(file.string() + ": cannot write");
}

int run_synth(const std::string& spec, const fs::path& rig_file, const fs::path& out,
              const std::vector<double>& k1, int views, int poses, std::uint64_t seed,
              const calib::RenderOptions& render, bool one_axis) {
  const calib::Board board = calib::parse_board(spec);
  auto rig = vvs::camera::load_stereo_calibration(rig_file);
  for (auto* c : {&rig.left, &rig.right}) {
    c->distortion.resize(std::max<std::size_t>(c->distortion.size(), 5), 0.0);
    if (!k1.empty()) c->distortion[0] = k1[0];
  }
  fs::create_directories(out / "stereo/left");
  fs::create_directories(out / "stereo/right");
  fs::create_directories(out / "hand-eye");
  const calib::BoardRenderer left(board, rig.left, render), right(board, rig.right, render);
  const auto stereo = calib::stereo_board_poses(board, rig, views, seed);
  for (std::size_t k = 0; k < stereo.size(); ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "view-%02zu.png", k);
    write_png(out / "stereo/left" / name, left.render(stereo[k], 2 * k + seed));
    write_png(out / "stereo/right" / name,
              right.render(rig.right_T_left * stereo[k], 2 * k + 1 + seed));
  }
  calib::save_stereo_calibration(out / "truth-rig.yaml", rig,
                                 {"ground truth of vvs-calibrate synth (" + spec + ")"});
  const auto scene = calib::hand_eye_scene(board, rig.left, poses, seed, one_axis);
  std::vector<calib::RobotPose> robot;
  for (std::size_t k = 0; k < scene.base_T_hand.size(); ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "pose-%02zu.png", k);
    write_png(out / "hand-eye" / name, left.render(scene.camL_T_board[k], 1000 + k + seed));
    robot.push_back({name, scene.base_T_hand[k], 0});
  }
  calib::save_robot_poses(out / "hand-eye/poses.csv", robot);
  calib::CameraToBase truth;
  truth.base_T_camL = scene.base_T_camL;
  truth.hand_T_board = scene.hand_T_board;
  truth.board = spec;
  calib::save_camera_to_base(out / "truth-camera-to-base.yaml", truth);
  std::printf(
      "vvs-calibrate synth: wrote %zu stereo pairs to %s, %zu robot poses to %s, and the "
      "ground truth (truth-rig.yaml, truth-camera-to-base.yaml)\n",
      stereo.size(), (out / "stereo").c_str(), robot.size(), (out / "hand-eye").c_str());
  return 0;
}

int run_print(const std::string& spec, const fs::path& out, int pixels_per_square) {
  const calib::Board board = calib::parse_board(spec);
  const calib::BoardImage img = calib::draw_board(board, pixels_per_square, 1.0);
  write_png(out, img.image);
  std::printf("wrote %s: %dx%d pixels; print at %.1f dpi for %.1f mm squares, then measure them\n",
              out.c_str(), img.image.cols, img.image.rows,
              pixels_per_square / (board.square_m * 1e3) * 25.4, board.square_m * 1e3);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vvs-calibrate: stereo and camera-to-base calibration from board images"};
  app.require_subcommand(1);
  std::string spec;
  const std::string board_help =
      "chessboard:COLSxROWS:SQUARE_MM (inner corners) or "
      "charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT (squares), e.g. chessboard:9x6:25";

  auto* stereo = app.add_subcommand("stereo", "calibrate a stereo pair from board image pairs");
  std::string pairs, out_rig;
  calib::StereoOptions so;
  bool k3 = false, fix_intrinsics = false;
  stereo->add_option("--board", spec, board_help)->required();
  stereo->add_option("--pairs", pairs, "folder with left/ and right/ images matched by name")
      ->required();
  stereo->add_option("--out", out_rig, "stereo calibration to write (FileStorage YAML)")
      ->required();
  stereo->add_option("--min-views", so.min_views, "views needed per camera and pair")
      ->check(CLI::Range(3, 1000));
  stereo->add_flag("--k3", k3, "also fit k3 (wide-angle lenses)");
  stereo->add_flag("--fix-intrinsics", fix_intrinsics,
                   "keep each camera's own intrinsics in the stereo fit");

  auto* he = app.add_subcommand("hand-eye", "camera-to-base calibration, board on the robot hand");
  std::string rig, poses, images, out_c2b;
  calib::HandEyeOptions ho;
  std::vector<double> robot_accuracy;
  bool closed_form = false;
  he->add_option("--board", spec, board_help)->required();
  he->add_option("--rig", rig, "the stereo calibration (the left camera's intrinsics are used)")
      ->required();
  he->add_option("--poses", poses, "robot poses CSV: image,x_mm,y_mm,z_mm,qw,qx,qy,qz")->required();
  he->add_option("--images", images, "folder of the left camera's images named in the CSV")
      ->required();
  he->add_option("--out", out_c2b, "camera-to-base file to write")->required();
  he->add_option("--min-views", ho.min_views, "poses needed")->check(CLI::Range(3, 1000));
  he->add_option("--robot-accuracy", robot_accuracy,
                 "how far the reported robot poses may be off: MM DEG (default 0.05 0.01)")
      ->expected(2);
  he->add_flag("--closed-form", closed_form, "skip the joint refinement (Shah's method only)");

  auto* synth = app.add_subcommand("synth", "write synthetic board images with ground truth");
  std::string out_dir;
  std::vector<double> k1;
  int views = 20, robot_poses = 10;
  std::uint64_t seed = 1;
  calib::RenderOptions ro;
  bool one_axis = false;
  synth->add_option("--board", spec, board_help)->required();
  synth->add_option("--rig", rig, "the stereo calibration to render for")->required();
  synth->add_option("--out", out_dir, "folder to write")->required();
  synth->add_option("--k1", k1, "radial distortion of both cameras (default: the rig's)")
      ->expected(1);
  synth->add_option("--views", views, "stereo pairs")->check(CLI::Range(1, 500));
  synth->add_option("--poses", robot_poses, "robot poses")->check(CLI::Range(1, 500));
  synth->add_option("--seed", seed, "poses and noise");
  synth->add_option("--noise", ro.noise_sigma, "noise sigma, grey levels")
      ->check(CLI::Range(0.0, 50.0));
  synth->add_flag("--one-axis", one_axis, "robot rotations all about the hand's z (degenerate)");

  auto* print = app.add_subcommand("print", "draw a board to print");
  std::string out_png;
  int pixels_per_square = 100;
  print->add_option("--board", spec, board_help)->required();
  print->add_option("--out", out_png, "PNG to write")->required();
  print->add_option("--px-per-square", pixels_per_square, "pixels per square")
      ->check(CLI::Range(8, 2000));
  CLI11_PARSE(app, argc, argv);

  try {
    if (stereo->parsed()) {
      so.fix_k3 = !k3;
      so.refine_jointly = !fix_intrinsics;
      return run_stereo(spec, pairs, out_rig, so);
    }
    if (he->parsed()) {
      if (!robot_accuracy.empty()) {
        if (!(robot_accuracy[0] > 0 && robot_accuracy[1] > 0))
          throw calib::CalibError("--robot-accuracy: both values must be positive");
        ho.robot_translation_mm = robot_accuracy[0];
        ho.robot_rotation_deg = robot_accuracy[1];
      }
      ho.refine = !closed_form;
      return run_hand_eye(spec, rig, poses, images, out_c2b, ho);
    }
    if (synth->parsed())
      return run_synth(spec, rig, out_dir, k1, views, robot_poses, seed, ro, one_axis);
    return run_print(spec, out_png, pixels_per_square);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vvs-calibrate: %s\n", e.what());
    return 2;
  }
}
