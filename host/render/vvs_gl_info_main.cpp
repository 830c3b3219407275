// vvs-gl-info: creates the vision server's headless OpenGL context the way the renderer
// does and prints what it reports, so an operator can check a machine (GPU PC: device
// platform on NVIDIA's EGL; CI: Mesa surfaceless, llvmpipe). Exit 1 with the reason when
// no usable EGL/OpenGL 4.5 core context exists.
#include <cstdio>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>

#include "host/render/gl_context.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Create the headless OpenGL 4.5 core context (EGL) and print what it reports"};
  std::string platform = "auto";
  int device = -1;
  bool debug = false;
  app.add_option("--platform", platform,
                 "EGL platform: auto (device, then surfaceless), "
                 "device (EGL_EXT_platform_device), surfaceless (Mesa)")
      ->check(CLI::IsMember({"auto", "device", "surfaceless"}))
      ->capture_default_str();
  app.add_option("--device", device, "device platform: index of the EGL device to use")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--debug-context", debug, "create a debug context");
  CLI11_PARSE(app, argc, argv);

  try {
    vvs::render::GlContextOptions options;
    options.platform = vvs::render::parse_egl_platform(platform);
    if (device >= 0) options.device_index = device;
    options.debug_context = debug;
    const vvs::render::GlContext context(options);
    std::fputs(vvs::render::describe(context.info()).c_str(), stdout);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vvs-gl-info: %s\n", e.what());
    return 1;
  }
}
