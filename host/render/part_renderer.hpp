#pragma once
// Renders parts for one calibrated (pinhole) camera into offscreen targets:
// shaded intensity (texture, vertex colours or base colour, lit as Shading says),
// metric depth (camera-frame z in metres, 0 where nothing is) and a mask of
// part ids (1 + the id add_part() returned; 0 = background), all in one pass
// with a depth test, for the whole image or a sub-window with the same
// intrinsics (cost follows the part's size). Images come back with the image's
// top row first (see projection.hpp), as OpenCV expects.
//
// Thread rule: every method runs on the GlContext's owning thread (checked).
// A batch renders one part at up to max_batch poses in one instanced pass into
// the layers of array targets (layer k = pose k; the paper renders 16 at once);
// a plain render is a batch of one in layer 0.
// Set-up (constructor, add_part) allocates; render/read allocate nothing once
// the output images have their size. PBO readback and the GPU kernels are
// in async_readback.hpp, ssd_kernel.hpp and normal_equations_kernel.hpp.

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>
#include <epoxy/gl.h>
#include <opencv2/core.hpp>

#include "host/camera/stereo_calibration.hpp"
#include "host/parts/part_model.hpp"
#include "host/render/gl_context.hpp"
#include "host/render/projection.hpp"
#include "host/render/shading.hpp"

namespace vvs::render {

// The render targets, and how each comes back: CV_8UC3 RGB, CV_32FC1 metres
// (0 where nothing is), CV_8UC1 part ids, CV_16UC1 faces (1 + the triangle's
// index in its part's mesh, at most 65535; 0 where nothing is).
enum class Target { color, depth, mask, face };
struct PixelFormat {
  GLenum format, type;
  int cv_type;
};
PixelFormat pixel_format(Target target);

struct SceneItem {
  int part = 0;                                                     // from add_part()
  Eigen::Isometry3d camera_T_part = Eigen::Isometry3d::Identity();  // metres
};

class PartRenderer {
 public:
  static constexpr int kMaxBatch = 16;
  PartRenderer(GlContext& context, const camera::Intrinsics& camera, int max_batch = kMaxBatch,
               double near_m = 0.02, double far_m = 10.0);
  ~PartRenderer();
  PartRenderer(const PartRenderer&) = delete;
  PartRenderer& operator=(const PartRenderer&) = delete;

  int add_part(const parts::Mesh& mesh);  // uploads it; returns its id
  // Applies to the following renders; throws as check_shading() does.
  void set_shading(const Shading& shading);
  const Shading& shading() const { return shading_; }

  // Renders the items (one scene, depth-tested) into `window` of the image.
  void render(const std::vector<SceneItem>& scene, const Window& window);
  void render(const std::vector<SceneItem>& scene) { render(scene, full_window()); }
  // One part at each of `poses` (1..max_batch), pose k into layer k, in one pass.
  void render_batch(int part, const std::vector<Eigen::Isometry3d>& poses, const Window& window);

  // The last render's images, window-sized; `layer` picks a batch element.
  // Synchronous (the GPU finishes first); AsyncReadback overlaps the copy.
  void read(Target target, cv::Mat& out, int layer = 0);
  void read_color(cv::Mat& rgb, int layer = 0) { read(Target::color, rgb, layer); }
  void read_depth(cv::Mat& depth_m, int layer = 0) { read(Target::depth, depth_m, layer); }
  void read_mask(cv::Mat& ids, int layer = 0) { read(Target::mask, ids, layer); }
  void read_faces(cv::Mat& faces, int layer = 0) { read(Target::face, faces, layer); }
  void read_intensity(cv::Mat& grey, int layer = 0);  // CV_8UC1

  Window full_window() const { return {0, 0, camera_.width, camera_.height}; }

  // For the GPU kernels that read the last render where it lies (no readback):
  // RGBA8 colour, R8UI mask and R32F depth array textures, the window and the
  // layers used.
  GLuint texture(Target target) const {
    return target == Target::color   ? color_
           : target == Target::depth ? depth_
           : target == Target::mask  ? mask_
                                     : face_;
  }
  GLuint color_texture() const { return color_; }
  GLuint mask_texture() const { return mask_; }
  GLuint depth_texture() const { return depth_; }
  const camera::Intrinsics& camera() const { return camera_; }
  const Window& last_window() const { return last_; }
  int last_layers() const { return layers_; }

 private:
  struct GpuMesh {
    GLuint vao = 0, vbo = 0, ibo = 0, texture = 0;
    GLsizei indices = 0;
    int mode = 2;  // 0 texture, 1 vertex colour, 2 base colour
    Eigen::Vector3f base_color;
  };
  void begin(const Window& win, int layers);
  void draw(int part, const Eigen::Isometry3d* poses, int count, int layer0);

  GlContext& ctx_;
  camera::Intrinsics camera_;
  int max_batch_;
  double near_m_, far_m_;
  Window last_{};
  int layers_ = 0;
  std::array<Eigen::Matrix4f, kMaxBatch> matrices_{};
  Shading shading_;
  cv::Mat rgb_;  // read_intensity's scratch
  GLuint program_ = 0, fbo_ = 0, color_ = 0, depth_ = 0, mask_ = 0, face_ = 0, zbuffer_ = 0;
  std::vector<GpuMesh> meshes_;
};

}  // namespace vvs::render
