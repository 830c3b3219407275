// vvs-synth: writes a synthetic stereo sequence with ground truth (format:
// docs/sequences.md), e.g.
//   vvs-synth --scene cd --motion table2 --frames 300 --noise 2 --out /tmp/cd-table2
#include <cstdio>
#include <filesystem>
#include <string>

#include <CLI/CLI.hpp>

#include "host/synth/generator.hpp"

namespace {
// Installed (/usr/bin/vvs-synth) the defaults are the packaged data beside it
// (/usr/share/vvs); run from the build tree, the source tree's hw/models/.
std::filesystem::path data_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const auto installed = exe.parent_path().parent_path() / "share" / "vvs";
    if (std::filesystem::exists(installed / "parts", ec)) return installed;
  }
  return VVS_SOURCE_MODELS;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vvs-synth: synthetic stereo sequences of the parts with ground-truth poses"};
  vvs::synth::GeneratorSpec spec;
  std::string out, platform = "auto";
  std::vector<double> noise{2.0};
  spec.calibration = data_dir() / "cameras" / "paper-stereo.yaml";
  spec.parts_dir = data_dir() / "parts";
  app.add_option("--calibration", spec.calibration, "stereo calibration (OpenCV FileStorage)");
  app.add_option("--parts", spec.parts_dir, "folder with plug.yaml, jack.yaml, cd.yaml");
  app.add_option("--scene", spec.scene, "cd | plug-jack")
      ->check(CLI::IsMember({"cd", "plug-jack"}));
  app.add_option("--motion", spec.motion, "static | table2 | table2-fast | leave-view | approach")
      ->check(CLI::IsMember({"static", "table2", "table2-fast", "leave-view", "approach"}));
  app.add_option("--frames", spec.frames, "frames to write; 0 = the motion's whole duration")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--fps", spec.fps, "frame rate")->check(CLI::PositiveNumber);
  app.add_option("--noise", noise, "noise sigma in grey levels: one value, or left right")
      ->expected(1, 2);
  app.add_flag("--illumination-change", spec.illumination_change,
               "gain 1 -> 0.7, bias +8 over the middle third");
  app.add_flag("--occlusion", spec.occlusion, "a bar sweeps across the moving part");
  app.add_option("--blur", spec.blur_sigma, "Gaussian blur sigma in pixels");
  app.add_option("--supersample", spec.supersample,
                 "samples per pixel per axis (the sensor's area integration)")
      ->check(CLI::Range(1, 8));
  app.add_option("--seed", spec.seed, "noise and texture seed");
  std::vector<double> light;
  app.add_option("--light", light,
                 "a lamp, not the headlight: direction towards it in the left camera's frame "
                 "(x right, y down, z forward)")
      ->expected(3);
  app.add_option("--ambient", spec.shading.ambient, "ambient share of the lighting")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--diffuse", spec.shading.diffuse, "diffuse share of the lighting")
      ->check(CLI::Range(0.0, 2.0));
  app.add_option("--specular", spec.shading.specular, "white Blinn-Phong highlights")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--shininess", spec.shading.shininess, "highlight exponent")
      ->check(CLI::Range(1.0, 1000.0));
  app.add_flag("--untextured", spec.untextured, "each part in one colour (its texture's mean)");
  app.add_option("--out", out, "output folder")->required();
  app.add_option("--platform", platform, "EGL platform: auto | device | surfaceless");
  CLI11_PARSE(app, argc, argv);
  if (!light.empty()) {
    spec.shading.light_direction = Eigen::Vector3d(light[0], light[1], light[2]);
    if (spec.shading.light_direction.norm() < 1e-9) {
      std::fprintf(stderr, "vvs-synth: --light must not be zero\n");
      return 2;
    }
  }
  spec.noise_left = noise.front();
  spec.noise_right = noise.back();
  try {
    vvs::render::GlContextOptions options;
    options.platform = vvs::render::parse_egl_platform(platform);
    vvs::render::GlContext ctx{options};
    vvs::synth::write_sequence(ctx, spec, out, [](int k, int n) {
      if (k % 50 == 0 || k + 1 == n) std::fprintf(stderr, "\rvvs-synth: frame %d/%d", k + 1, n);
    });
    std::fprintf(stderr, "\n");
    std::printf("vvs-synth: wrote %s (%s, %s)\n", out.c_str(), spec.scene.c_str(),
                spec.motion.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "\nvvs-synth: %s\n", e.what());
    return 1;
  }
  return 0;
}
