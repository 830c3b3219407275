// vvs-render: renders a part at a pose for one camera of a stereo calibration
// into PNG files, to check calibrations and models by eye.
//   vvs-render --calibration hw/models/cameras/paper-stereo.yaml --camera left
//              --part hw/models/parts/plug.yaml --pose 0,0,400,20,30,0 --out /tmp/plug
// The pose is the part in the LEFT camera's frame (the paper's Σ_L): x, y, z in
// mm, then roll, pitch, yaw in degrees (R = Rz(yaw)·Ry(pitch)·Rx(roll)); for
// the right camera it goes through the calibration's extrinsics. Writes
// OUT-color.png (RGB), OUT-depth.png (16-bit, 0.1 mm per unit, 0 = nothing)
// and OUT-mask.png (255 where the part is), and prints a summary line.
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "host/render/part_renderer.hpp"

namespace {

std::vector<double> parse_list(const std::string& s, std::size_t n, const char* what) {
  std::vector<double> v;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');) {
    std::size_t used = 0;
    v.push_back(std::stod(item, &used));
    if (used != item.size())
      throw std::invalid_argument(std::string(what) + ": not a number: " + item);
  }
  if (v.size() != n)
    throw std::invalid_argument(std::string(what) + ": expected " + std::to_string(n) +
                                " comma-separated numbers, got " + std::to_string(v.size()));
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vvs-render: a part at a pose, rendered for a calibrated camera, into PNG files"};
  std::string calibration, part_file, camera = "left", pose_text, out, window_text,
                                      platform = "auto";
  app.add_option("--calibration", calibration, "OpenCV FileStorage stereo calibration")->required();
  app.add_option("--camera", camera, "left | right")->check(CLI::IsMember({"left", "right"}));
  app.add_option("--part", part_file, "part description (hw/models/parts/*.yaml)")->required();
  app.add_option("--pose", pose_text, "x,y,z (mm), roll,pitch,yaw (deg) in the left camera frame")
      ->required();
  app.add_option("--out", out, "output prefix: OUT-color.png, OUT-depth.png, OUT-mask.png")
      ->required();
  app.add_option("--window", window_text, "x0,y0,width,height: render only this sub-window");
  app.add_option("--platform", platform, "EGL platform: auto | device | surfaceless");
  CLI11_PARSE(app, argc, argv);
  try {
    const auto rig = vvs::camera::load_stereo_calibration(calibration);
    const auto part = vvs::parts::load_part(part_file);
    const auto p = parse_list(pose_text, 6, "--pose");
    constexpr double deg = std::numbers::pi / 180;
    Eigen::Isometry3d left_T_part = Eigen::Isometry3d::Identity();
    left_T_part.linear() = (Eigen::AngleAxisd(p[5] * deg, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(p[4] * deg, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(p[3] * deg, Eigen::Vector3d::UnitX()))
                               .toRotationMatrix();
    left_T_part.translation() = Eigen::Vector3d(p[0], p[1], p[2]) * 1e-3;
    const bool right = camera == "right";
    const auto& cam = right ? rig.right : rig.left;
    const Eigen::Isometry3d camera_T_part = right ? rig.right_T_left * left_T_part : left_T_part;
    vvs::render::GlContext ctx({vvs::render::parse_egl_platform(platform), std::nullopt, false});
    vvs::render::PartRenderer renderer(ctx, cam, 1);
    const int id = renderer.add_part(part.mesh);
    vvs::render::Window win = renderer.full_window();
    if (!window_text.empty()) {
      const auto w = parse_list(window_text, 4, "--window");
      win = {static_cast<int>(w[0]), static_cast<int>(w[1]), static_cast<int>(w[2]),
             static_cast<int>(w[3])};
    }
    renderer.render({{id, camera_T_part}}, win);
    cv::Mat rgb, depth, mask;
    renderer.read_color(rgb);
    renderer.read_depth(depth);
    renderer.read_mask(mask);
    cv::Mat bgr, depth16, mask8;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    depth.convertTo(depth16, CV_16U, 1e4);  // 0.1 mm per unit
    mask8 = (mask == id + 1);
    for (const auto& [suffix, img] :
         {std::pair{"-color.png", &bgr}, std::pair{"-depth.png", &depth16},
          std::pair{"-mask.png", &mask8}})
      if (!cv::imwrite(out + suffix, *img))
        throw std::runtime_error("cannot write " + out + suffix);
    double zmin = 0, zmax = 0;
    cv::minMaxLoc(depth, nullptr, &zmax);
    cv::minMaxLoc(depth, &zmin, nullptr, nullptr, nullptr, mask8);
    std::printf(
        "vvs-render: %s on the %s camera (%s): %dx%d window at (%d, %d), part_pixels=%d "
        "depth_mm=[%.1f, %.1f], wrote %s-{color,depth,mask}.png\n",
        part.name.c_str(), camera.c_str(), ctx.info().gl_renderer.c_str(), win.width, win.height,
        win.x0, win.y0, cv::countNonZero(mask8), zmin * 1e3, zmax * 1e3, out.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vvs-render: %s\n", e.what());
    return 2;
  }
}
