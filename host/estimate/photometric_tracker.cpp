#include "host/estimate/photometric_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

namespace vvs::estimate {
namespace {

constexpr int kCameras = 2;
constexpr int kParams = 10;  // ξ (6), a_L, b_L, a_R, b_R
using Mat10 = Eigen::Matrix<double, kParams, kParams>;
using Vec10 = Eigen::Matrix<double, kParams, 1>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
// A region's appearance: image ≈ m[0] · render + m[1] + m[2] x + m[3] y.
using Map = std::array<float, 4>;

inline float through(const Map& m, float render, float x, float y) {
  return m[0] * render + m[1] + m[2] * x + m[3] * y;
}

// The centre, in level-0 pixels, of sample f (along one axis) of a window
// starting at pixel w0 of level l rendered with ss samples per pixel.
inline float sample_centre(int w0, int f, int ss, int l) {
  return (static_cast<float>(w0 * ss + f) + 0.5f) * static_cast<float>(1 << l) /
             static_cast<float>(ss) -
         0.5f;
}

struct TemplatePoint {
  Eigen::Vector3f p;  // part frame, metres
  float t;            // rendered intensity, grey levels
};

struct Template {
  std::vector<TemplatePoint> points;
  Eigen::Isometry3d rendered_at = Eigen::Isometry3d::Identity();  // left camera pose
  // Where the other parts were (their estimates) when it was rendered: they
  // hide some of this part, so the template is stale when they move too.
  std::vector<Eigen::Isometry3d> others_at;
  bool valid = false;
};

struct View {  // one camera at one pyramid level
  camera::Intrinsics k;
  std::unique_ptr<render::PartRenderer> renderer;  // at k.scaled(template_supersample)
};

struct PartState {
  bool started = false, lost = false, has_prev = false;
  // Where the part last stood still (tracked, barely moved since the frame
  // before): the search while lost covers it too.
  Eigen::Isometry3d rest = Eigen::Isometry3d::Identity();
  bool has_rest = false;
  bool measured = false;  // `pose` came from tracking (not from start())
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity(), prev = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d last_good = Eigen::Isometry3d::Identity();
  // Where the last frame left the part, before any predict_motion(): what
  // "coming to rest" is judged against.
  Eigen::Isometry3d last_frame = Eigen::Isometry3d::Identity();
  bool predicted = false;  // predict_motion() moved `pose` since the last frame
  std::array<std::vector<Template>, kCameras> templates;  // [camera][level]
  // Gain and bias per level and camera: a coarse level's (its renders blur
  // edges differently from pyrDown) must not leak into the finer ones.
  std::vector<std::array<double, kCameras>> a, b;
  // Learned appearance: a map of the render's grey per region and camera,
  // image ≈ gain · render + c0 + c1 x + c2 y in level-0 pixels (NaN gain: not
  // yet seen), and the last measurement,
  // where the full-resolution template was rendered.
  std::array<std::vector<Map>, kCameras> gain, seen;
  // The last measurement's median image / render ratio per region (NaN: none)
  // and its number of samples: what the light is estimated from.
  std::array<std::vector<float>, kCameras> seen_ratio;
  std::array<std::vector<int>, kCameras> seen_count;
  // Light evidence per camera, decayed per tracked frame: the normal equations
  // of image / albedo ≈ α + n·w over the regions seen (n towards the camera,
  // left camera frame), and Σ weight · (image / albedo)².
  std::array<Eigen::Matrix4d, kCameras> light_info;
  std::array<Eigen::Vector4d, kCameras> light_rhs;
  std::array<double, kCameras> light_ss{};
  std::array<Eigen::Isometry3d, kCameras> seen_at;
  std::array<bool, kCameras> seen_valid{};
  double typical_correlation = 1;  // of the tracked frames, smoothed
  // The appearance is the first look's guess (at a start pose that may be off)
  // until the first good fit measures it where the part really is.
  bool provisional = true;
  Eigen::AlignedBox3f bounds;
  void reset_appearance(int regions) {
    for (int j = 0; j < kCameras; ++j) {
      gain[static_cast<std::size_t>(j)].assign(static_cast<std::size_t>(regions), {NAN, 0, 0, 0});
      seen[static_cast<std::size_t>(j)].assign(static_cast<std::size_t>(regions), {NAN, 0, 0, 0});
      seen_ratio[static_cast<std::size_t>(j)].assign(static_cast<std::size_t>(regions), NAN);
      seen_count[static_cast<std::size_t>(j)].assign(static_cast<std::size_t>(regions), 0);
      seen_valid[static_cast<std::size_t>(j)] = false;
      light_info[static_cast<std::size_t>(j)].setZero();
      light_rhs[static_cast<std::size_t>(j)].setZero();
      light_ss[static_cast<std::size_t>(j)] = 0;
    }
    typical_correlation = 1;
    provisional = true;
  }
  void reset_photometric(int levels) {
    a.assign(static_cast<std::size_t>(levels), {1, 1});
    b.assign(static_cast<std::size_t>(levels), {0, 0});
  }
};

struct Eval {
  Mat10 h = Mat10::Zero();
  Vec10 g = Vec10::Zero();
  double cost = 0;
  int total = 0, valid = 0, inliers = 0;
  std::array<double, kCameras> sigma{};
  // Zero-mean normalised cross-correlation of template and image per camera
  // (independent of gain, bias and of σ): the absolute test of a fit.
  std::array<double, kCameras> correlation{};
  bool converged = false;  // refine() stopped at a minimum, not at its iteration cap
};

Eigen::Isometry3d exp_update(const Vec6& xi) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w = xi.tail<3>();
  if (w.norm() > 0) t.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  t.translation() = xi.head<3>();
  return t;
}

bool moved(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double dt, double dr) {
  return (a.translation() - b.translation()).norm() > dt ||
         Eigen::AngleAxisd(a.linear() * b.linear().transpose()).angle() > dr;
}

// Bilinear sample of a CV_32F image at (x, y), 0 <= x < cols - 1, 0 <= y < rows - 1.
inline float sample(const cv::Mat& img, float x, float y) {
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const float fx = x - static_cast<float>(x0), fy = y - static_cast<float>(y0);
  const float* r0 = img.ptr<float>(y0) + x0;
  const float* r1 = img.ptr<float>(y0 + 1) + x0;
  return (r0[0] * (1 - fx) + r0[1] * fx) * (1 - fy) + (r1[0] * (1 - fx) + r1[1] * fx) * fy;
}

}  // namespace

struct PhotometricTracker::Impl {
  render::GlContext& ctx;
  camera::StereoCalibration rig;
  PhotometricOptions o;
  std::array<Eigen::Isometry3d, kCameras> e;           // left -> camera j
  std::array<std::vector<View>, kCameras> views;       // [camera][level]
  std::array<std::vector<cv::Mat>, kCameras> raw;      // CV_32F per level
  std::array<std::vector<cv::Mat>, kCameras> pyramid;  // the same, smoothed
  int levels_built = 0;                                // this frame's
  std::vector<PartState> parts;
  // Scratch reused every frame.
  cv::Mat fine_grey, fine_depth, fine_ids, fine_mask, fine_f, intensity, depth, coverage, tgrad_x,
      tgrad_y;
  cv::Mat other_mask, other_fine, other_grey, other_cov;  // the other parts' samples in a window
  cv::Mat fine_faces, fine_cov;
  // Per part: each triangle's region (triangles grouped by normal), how many,
  // and each region's normal (part frame).
  std::vector<std::vector<std::uint16_t>> region_of;
  std::vector<int> region_count;
  std::vector<std::vector<Eigen::Vector3d>> region_normal;
  // The templates' light model now (the light direction in the left camera's
  // frame): o.shading until the images say otherwise. The scene's, not a
  // part's: start() keeps it.
  render::Shading shading;
  struct Sample {
    float t, i;  // render, image
    float x, y;  // pixel centre, in level-0 pixels
  };
  std::vector<std::vector<Sample>> samples;  // per region, scratch
  std::vector<float> scratch;
  std::vector<render::SceneItem> scene;
  cv::Mat not_mask;
  struct Residual {
    float r, t;
    Eigen::Matrix<float, 6, 1> j;
    int camera;
  };
  std::vector<Residual> residuals;
  std::vector<float> abs_r;
  struct Candidate {
    float magnitude;
    int x, y;
  };
  std::vector<Candidate> candidates;
  int renders = 0;

  Impl(render::GlContext& c, const camera::StereoCalibration& r, const std::vector<parts::Mesh>& m,
       const PhotometricOptions& opt)
      : ctx(c), rig(r), o(opt), shading(opt.shading) {
    if (o.levels < 1 || o.levels > 5) throw std::invalid_argument("ours: levels must be 1..5");
    if (o.max_points < 20 || o.max_iterations < 1 || o.cell_px < 1 || o.template_supersample < 1 ||
        o.template_supersample > 4)
      throw std::invalid_argument(
          "ours: max_points >= 20, max_iterations >= 1, cell_px >= 1, template_supersample 1..4");
    e[0] = Eigen::Isometry3d::Identity();
    e[1] = rig.right_T_left;
    for (int j = 0; j < kCameras; ++j) {
      const camera::Intrinsics& full = j == 0 ? rig.left : rig.right;
      camera::Intrinsics k = full.scaled(1.0);
      for (int l = 0; l < o.levels; ++l) {
        if (l > 0) k = k.scaled(0.5);  // a cv::pyrDown level
        View v;
        v.k = k;
        v.renderer = std::make_unique<render::PartRenderer>(ctx, k.scaled(o.template_supersample),
                                                            1, 0.02, 5.0);
        for (const auto& mesh : m) v.renderer->add_part(mesh);
        views[static_cast<std::size_t>(j)].push_back(std::move(v));
      }
    }
    set_shading(shading);
    parts.resize(m.size());
    for (const auto& mesh : m) group_regions(mesh);
    for (std::size_t i = 0; i < m.size(); ++i) {
      parts[i].bounds = m[i].bounds;
      parts[i].reset_appearance(region_count[i]);
      for (auto& t : parts[i].templates) t.resize(static_cast<std::size_t>(o.levels));
      parts[i].reset_photometric(o.levels);
    }
  }

  // Groups a mesh's triangles by normal: a flat region is lit alike all over
  // (one gain), whatever the real lights.
  void group_regions(const parts::Mesh& mesh) {
    std::vector<Eigen::Vector3f> normals;
    std::vector<std::uint16_t> of(mesh.triangles(), 0);
    const float cos_max = static_cast<float>(std::cos(o.region_angle_rad));
    for (std::size_t t = 0; t < mesh.triangles(); ++t) {
      const Eigen::Vector3f& p0 = mesh.positions[mesh.indices[3 * t]];
      const Eigen::Vector3f& p1 = mesh.positions[mesh.indices[3 * t + 1]];
      const Eigen::Vector3f& p2 = mesh.positions[mesh.indices[3 * t + 2]];
      const Eigen::Vector3f n = (p1 - p0).cross(p2 - p0);
      if (n.norm() <= 0) continue;  // degenerate: never drawn
      const Eigen::Vector3f u = n.normalized();
      std::size_t r = 0;
      float best = -2;
      for (std::size_t k = 0; k < normals.size(); ++k) {
        const float d = normals[k].dot(u);
        if (d > best) best = d, r = k;
      }
      if (best < cos_max && normals.size() < 1024) {
        r = normals.size();
        normals.push_back(u);
      }
      of[t] = static_cast<std::uint16_t>(r);
    }
    region_of.push_back(std::move(of));
    region_count.push_back(std::max<int>(1, static_cast<int>(normals.size())));
    std::vector<Eigen::Vector3d> n(static_cast<std::size_t>(region_count.back()),
                                   Eigen::Vector3d::UnitZ());
    for (std::size_t k = 0; k < normals.size(); ++k) n[k] = normals[k].cast<double>();
    region_normal.push_back(std::move(n));
  }

  // Every renderer draws with `sh` (its light turned into that camera's frame).
  void set_shading(const render::Shading& sh) {
    for (int j = 0; j < kCameras; ++j) {
      render::Shading in_camera = sh;
      in_camera.light_direction = e[static_cast<std::size_t>(j)].linear() * sh.light_direction;
      for (View& v : views[static_cast<std::size_t>(j)]) v.renderer->set_shading(in_camera);
    }
    shading = sh;
  }

  // Region r of part i at pose x, seen from camera j: its normal turned
  // towards the camera (the renderer is two-sided) and the direction to the
  // camera, both in the left camera's frame.
  std::pair<Eigen::Vector3d, Eigen::Vector3d> facing(int i, int r, int j,
                                                     const Eigen::Isometry3d& x) const {
    const Eigen::Vector3d view = view_from(x, j);
    Eigen::Vector3d n =
        x.linear() * region_normal[static_cast<std::size_t>(i)][static_cast<std::size_t>(r)];
    if (n.dot(view) < 0) n = -n;
    return {n, view};
  }

  // The direction from a part at x to camera j, left camera frame.
  Eigen::Vector3d view_from(const Eigen::Isometry3d& x, int j) const {
    return (e[static_cast<std::size_t>(j)].inverse().translation() - x.translation()).normalized();
  }

  // Towards the light of `sh` from a surface seen along `view` (a headlight
  // lights along the view).
  static Eigen::Vector3d towards_light(const render::Shading& sh, const Eigen::Vector3d& view) {
    return sh.light_direction.squaredNorm() > 0 ? sh.light_direction.normalized() : view;
  }

  // The shading model's factor for a surface of normal n seen along view
  // (the renderer's diffuse part: no highlights).
  static double shade(const render::Shading& sh, const Eigen::Vector3d& n,
                      const Eigen::Vector3d& view) {
    return sh.ambient + sh.diffuse * std::max(0.0, n.dot(towards_light(sh, view)));
  }

  // Median of v (reordered); v not empty.
  static float median(std::vector<float>& v) {
    auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    return *mid;
  }

  // Least squares plane v ≈ c0 + c1 x + c2 y over a region's samples, then
  // again without those off by more than 3 robust σ; returns that σ of the
  // residuals (what the plane does not explain: texture, noise, highlights).
  float fit_plane(const std::vector<Sample>& v, bool image, std::array<float, 3>& c) {
    float keep = 1e30f, sigma = 0;
    c = {0, 0, 0};
    for (int pass = 0; pass < 2; ++pass) {
      Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
      Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
      for (const Sample& p : v) {
        const float val = image ? p.i : p.t;
        if (std::abs(val - (c[0] + c[1] * p.x + c[2] * p.y)) > keep) continue;
        const Eigen::Vector3d row(1, p.x, p.y);
        a += row * row.transpose();
        rhs += row * val;
      }
      const Eigen::Vector3d sol = a.ldlt().solve(rhs);
      if (sol.allFinite())
        c = {static_cast<float>(sol[0]), static_cast<float>(sol[1]), static_cast<float>(sol[2])};
      scratch.clear();
      for (const Sample& p : v)
        scratch.push_back(std::abs((image ? p.i : p.t) - (c[0] + c[1] * p.x + c[2] * p.y)));
      sigma = 1.4826f * median(scratch);
      keep = 3 * std::max(0.5f, sigma);
    }
    return sigma;
  }

  // A first guess of the map image ≈ gain · render + plane(x, y) of one
  // region, for a pose that may be a few pixels off (a start pose): where the
  // image is much flatter there than the render (a part without the model's
  // texture), the image's own smooth shading (the plane alone, gain 0);
  // otherwise the ratio of the medians (a face lit more or less than the
  // render says). Medians and spreads barely move with misalignment,
  // highlights, shadows or an occluder over part of the region; flatness is
  // judged after the plane (smooth shading is not texture).
  Map guess_region(const std::vector<Sample>& v) {
    if (v.size() < 8) return {NAN, 0, 0, 0};
    std::array<float, 3> ci{}, ct{};
    const float si = fit_plane(v, true, ci);
    const float st = fit_plane(v, false, ct);
    scratch.clear();
    for (const Sample& p : v) scratch.push_back(p.i);
    const float mi = median(scratch);
    scratch.clear();
    for (const Sample& p : v) scratch.push_back(p.t);
    const float mt = median(scratch);
    const float g = mt >= 2 ? std::clamp(mi / mt, 0.05f, 20.0f) : 1.0f;
    const Map guess =
        mt < 2 || g * st > 2.5f * si + 1 ? Map{0, ci[0], ci[1], ci[2]} : Map{g, 0, 0, 0};
    return simplest(v, guess, {g, 0, 0, 0});
  }

  // The map fitted where the template lies on the part (the pose tracked):
  // least squares image ≈ gain · render + c0 + c1 x + c2 y, then again
  // without the samples off by more than 3 robust σ (highlights, shadows, a
  // neighbour's edge); the gain kept >= 0, and nearly 0 where the render has
  // no contrast to fit it with.
  Map fit_region(const std::vector<Sample>& v) {
    if (v.size() < 8) return {NAN, 0, 0, 0};
    // Coordinates about the region's centre, and slopes shrunk towards 0
    // unless the region spreads well beyond a few pixels: a thin sliver
    // fixes no slope across itself.
    double cx = 0, cy = 0;
    for (const Sample& p : v) cx += p.x, cy += p.y;
    cx /= static_cast<double>(v.size()), cy /= static_cast<double>(v.size());
    Eigen::Vector4d sol = Eigen::Vector4d::Zero();
    const auto value = [&](const Sample& p) {
      return sol[0] * p.t + sol[1] + sol[2] * (p.x - cx) + sol[3] * (p.y - cy);
    };
    double keep = 1e30;
    for (int pass = 0; pass < 2; ++pass) {
      Eigen::Matrix4d a = Eigen::Matrix4d::Zero();
      Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
      double n = 0;
      for (const Sample& p : v) {
        if (std::abs(p.i - value(p)) > keep) continue;
        const Eigen::Vector4d row(p.t, 1, p.x - cx, p.y - cy);
        a += row * row.transpose();
        rhs += row * p.i;
        n += 1;
      }
      if (n < 8) break;
      // A grey level of render contrast per sample at least, to fit a gain.
      a(0, 0) += n;
      a(2, 2) += 25 * n, a(3, 3) += 25 * n;
      Eigen::Vector4d next = a.ldlt().solve(rhs);
      if (!next.allFinite()) break;
      if (next[0] < 0) {  // an inverted face is no appearance: the plane alone
        next << 0, a.bottomRightCorner<3, 3>().ldlt().solve(rhs.tail<3>());
        if (!next.allFinite()) break;
      }
      sol = next;
      sol[0] = std::min(sol[0], 20.0);
      scratch.clear();
      for (const Sample& p : v) scratch.push_back(static_cast<float>(std::abs(p.i - value(p))));
      keep = 3 * std::max(0.5f, 1.4826f * median(scratch));
    }
    const Map full{static_cast<float>(sol[0]),
                   static_cast<float>(sol[1] - sol[2] * cx - sol[3] * cy),
                   static_cast<float>(sol[2]), static_cast<float>(sol[3])};
    scratch.clear();
    for (const Sample& p : v)
      if (p.t >= 2) scratch.push_back(p.i / p.t);
    const Map scaled{scratch.empty() ? 1.0f : std::clamp(median(scratch), 0.05f, 20.0f), 0, 0, 0};
    return simplest(v, full, scaled);
  }

  // Median image over median render of a region's samples (NaN where too
  // few or too dark to say).
  float ratio(const std::vector<Sample>& v) {
    if (v.size() < 8) return NAN;
    scratch.clear();
    for (const Sample& p : v) scratch.push_back(p.t);
    const float mt = median(scratch);
    if (mt < 2) return NAN;
    scratch.clear();
    for (const Sample& p : v) scratch.push_back(p.i);
    return median(scratch) / mt;
  }

  // The robust spread (σ) of a region's samples about a map.
  float spread(const std::vector<Sample>& v, const Map& m) {
    scratch.clear();
    for (const Sample& p : v) scratch.push_back(std::abs(p.i - through(m, p.t, p.x, p.y)));
    return 1.4826f * median(scratch);
  }

  // The simplest map that explains the region about as well as `fitted`:
  // every coefficient fitted moves the region's edges a little (a bias where
  // the render was right), so the render as it is, or `scaled`, where those
  // do, within noise.
  Map simplest(const std::vector<Sample>& v, const Map& fitted, const Map& scaled) {
    const float enough = 1.25f * spread(v, fitted) + 0.3f;
    if (spread(v, {1, 0, 0, 0}) <= enough) return {1, 0, 0, 0};
    if (spread(v, scaled) <= enough) return scaled;
    return fitted;
  }

  // Measures the image against the render per region in a template's window
  // (level 0, or while nothing is known), then draws the part's samples
  // through the learned maps. `fine_f` holds the window's samples (this part's
  // only), fine_faces their triangles, fine_mask where they are on this part.
  void apply_appearance(int i, int j, int l, const render::Window& win,
                        const Eigen::Isometry3d& x) {
    PartState& s = parts[static_cast<std::size_t>(i)];
    const auto ju = static_cast<std::size_t>(j);
    auto& gain = s.gain[ju];
    const std::vector<std::uint16_t>& regions = region_of[static_cast<std::size_t>(i)];
    const int nr = region_count[static_cast<std::size_t>(i)];
    const int ss = o.template_supersample;
    const auto region_at = [&](int fy, int fx) -> int {
      if (fine_mask.at<std::uint8_t>(fy, fx) == 0) return -1;
      const int f = fine_faces.at<std::uint16_t>(fy, fx) - 1;
      return f >= 0 && f < static_cast<int>(regions.size()) ? regions[static_cast<std::size_t>(f)]
                                                            : -1;
    };
    bool known = false;
    for (const auto& g : gain) known = known || std::isfinite(g[0]);
    if (l == 0 || !known) {
      samples.resize(static_cast<std::size_t>(nr));
      for (auto& v : samples) v.clear();
      const cv::Mat& img = raw[ju][static_cast<std::size_t>(l)];
      const auto level_scale = static_cast<float>(1 << l);  // to level-0 pixels
      // A pixel counts where it and its 8 neighbours lie wholly in one region
      // of this part: edges, the silhouette and blur stay out.
      for (int y = 1; y + 1 < win.height; ++y) {
        for (int q = 1; q + 1 < win.width; ++q) {
          const int r = region_at(y * ss, q * ss);
          if (r < 0) continue;
          bool inside = true;
          for (int fy = (y - 1) * ss; inside && fy < (y + 2) * ss; ++fy)
            for (int fx = (q - 1) * ss; inside && fx < (q + 2) * ss; ++fx)
              inside = region_at(fy, fx) == r;
          if (!inside) continue;
          float t = 0;
          for (int fy = y * ss; fy < (y + 1) * ss; ++fy)
            for (int fx = q * ss; fx < (q + 1) * ss; ++fx) t += fine_f.at<float>(fy, fx);
          samples[static_cast<std::size_t>(r)].push_back(
              {t / static_cast<float>(ss * ss), img.at<float>(y + win.y0, q + win.x0),
               (static_cast<float>(q + win.x0) + 0.5f) * level_scale - 0.5f,
               (static_cast<float>(y + win.y0) + 0.5f) * level_scale - 0.5f});
        }
      }
      auto& seen = s.seen[ju];
      for (int r = 0; r < nr; ++r) {
        auto& v = samples[static_cast<std::size_t>(r)];
        seen[static_cast<std::size_t>(r)] = known ? fit_region(v) : guess_region(v);
        s.seen_ratio[ju][static_cast<std::size_t>(r)] = ratio(v);
        s.seen_count[ju][static_cast<std::size_t>(r)] = static_cast<int>(v.size());
      }
      if (l == 0) {
        s.seen_at[ju] = x;
        s.seen_valid[ju] = true;
      }
      if (!known) gain = seen;  // the first look (at the start pose) is the appearance
    }
    // Regions not seen yet (a face that turns into view) keep the render's
    // shading, scaled as the seen regions are on average.
    Map fallback{1, 0, 0, 0};
    {
      double sum_g = 0, n = 0;
      for (const auto& g : gain)
        if (std::isfinite(g[0]) && g[0] > 0) sum_g += g[0], n += 1;
      if (n > 0) fallback = {static_cast<float>(sum_g / n), 0, 0, 0};
    }
    for (int fy = 0; fy < fine_f.rows; ++fy) {
      float* row = fine_f.ptr<float>(fy);
      const float py = sample_centre(win.y0, fy, ss, l);
      for (int fx = 0; fx < fine_f.cols; ++fx) {
        const int r = region_at(fy, fx);
        if (r < 0) continue;
        const Map& g = gain[static_cast<std::size_t>(r)];
        const Map& m = std::isfinite(g[0]) ? g : fallback;
        row[fx] = through(m, row[fx], sample_centre(win.x0, fx, ss, l), py);
      }
    }
  }

  // Draws the other parts' samples in `fine_f` (a window of part i's
  // template) through their own learned maps, where they have them.
  void map_others(int i, int j, int l, const render::Window& win) {
    const int ss = o.template_supersample;
    for (int fy = 0; fy < fine_f.rows; ++fy) {
      float* row = fine_f.ptr<float>(fy);
      const std::uint8_t* ids = fine_ids.ptr<std::uint8_t>(fy);
      const std::uint16_t* faces = fine_faces.ptr<std::uint16_t>(fy);
      const float py = sample_centre(win.y0, fy, ss, l);
      for (int fx = 0; fx < fine_f.cols; ++fx) {
        const int k = ids[fx] - 1;
        if (k < 0 || k == i || k >= static_cast<int>(parts.size())) continue;
        const auto& regions = region_of[static_cast<std::size_t>(k)];
        const int f = faces[fx] - 1;
        if (f < 0 || f >= static_cast<int>(regions.size())) continue;
        const Map& m = parts[static_cast<std::size_t>(k)]
                           .gain[static_cast<std::size_t>(j)][regions[static_cast<std::size_t>(f)]];
        if (!std::isfinite(m[0])) continue;
        row[fx] = through(m, row[fx], sample_centre(win.x0, fx, ss, l), py);
      }
    }
  }

  // After a tracked frame: the measurement taken near the result updates the
  // appearance (a measurement far from it saw the regions in the wrong place).
  void learn(int i, const Eigen::Isometry3d& x, double rate_in) {
    PartState& s = parts[static_cast<std::size_t>(i)];
    for (std::size_t j = 0; j < kCameras; ++j) {
      if (!s.seen_valid[j]) continue;
      s.seen_valid[j] = false;
      if (moved(x, s.seen_at[j], o.refresh_translation_m / 2, o.refresh_rotation_rad / 2)) continue;
      const auto rate = static_cast<float>(rate_in);
      for (std::size_t r = 0; r < s.gain[j].size(); ++r) {
        const Map& m = s.seen[j][r];
        if (!std::isfinite(m[0])) continue;
        Map& g = s.gain[j][r];
        if (!std::isfinite(g[0])) {
          g = m;
          continue;
        }
        for (int k = 0; k < 4; ++k) g[k] = (1 - rate) * g[k] + rate * m[k];
      }
      if (o.estimate_light) gather_light(i, static_cast<int>(j), x);
    }
    if (o.estimate_light) estimate_light(i, x);
  }

  // Adds the last measurement of camera j to part i's light evidence: per
  // region, image / albedo = ratio · (the shading it was rendered with), a
  // row [1, n] where the current model lights the region, [1, 0] where it
  // lies in shadow (ambient only).
  void gather_light(int i, int j, const Eigen::Isometry3d& x) {
    PartState& s = parts[static_cast<std::size_t>(i)];
    const auto ju = static_cast<std::size_t>(j);
    const auto keep = static_cast<double>(1 - o.light_rate);
    s.light_info[ju] *= keep;
    s.light_rhs[ju] *= keep;
    s.light_ss[ju] *= keep;
    for (std::size_t r = 0; r < s.seen_ratio[ju].size(); ++r) {
      const float q = s.seen_ratio[ju][r];
      if (!std::isfinite(q) || q <= 0) continue;
      const auto [n, view] = facing(i, static_cast<int>(r), j, x);
      const double model = shade(shading, n, view);
      Eigen::Vector4d row(1, 0, 0, 0);
      if (n.dot(towards_light(shading, view)) > 0) row.tail<3>() = n;
      const double w = std::min(s.seen_count[ju][r], 2000);
      s.light_info[ju] += w * row * row.transpose();
      s.light_rhs[ju] += w * row * (q * model);
      s.light_ss[ju] += w * (q * model) * (q * model);
    }
  }

  // The shading `sh` as the coefficients of image / albedo = α + n·w for
  // surfaces it lights, seen from camera j by part i (a headlight lights
  // along the view).
  Eigen::Vector4d as_light(const render::Shading& sh, int i, int j) const {
    const Eigen::Vector3d l =
        towards_light(sh, view_from(parts[static_cast<std::size_t>(i)].pose, j));
    Eigen::Vector4d x;
    x << sh.ambient, sh.diffuse * l;
    return x;
  }

  // What light x leaves unexplained of part i's evidence in camera j, at the
  // scale that fits it best: Σ w (s − k x·row)² minimised over k.
  double unexplained(const PartState& s, std::size_t j, const Eigen::Vector4d& x) const {
    const double xmx = x.dot(s.light_info[j] * x);
    const double xb = x.dot(s.light_rhs[j]);
    return xmx > 0 ? std::max(0.0, s.light_ss[j] - xb * xb / xmx) : s.light_ss[j];
  }

  // One light for the scene from the parts' and cameras' evidence: each fit
  // image / albedo ≈ α + n·w (its own scale: albedo and exposure differ),
  // normalised to α + |w| = 1, and averaged by weight, from those whose
  // regions' normals spread enough to fix the light in every direction (the
  // smallest eigenvalue of their weighted covariance at least
  // light_min_spread²: a part at rest shows two or three faces, which say
  // nothing of the light along their common edge). The light becomes the
  // model where it explains the evidence clearly better (less than 0.7 of
  // the variance the model leaves, and by more than 1 % of brightness) and
  // differs from it by more than light_change_rad or 0.02 of ambient: the
  // learned gains are then re-expressed against it and the templates
  // rendered again.
  void estimate_light(int tracked, const Eigen::Isometry3d& x) {
    double weight = 0;
    Eigen::Vector4d sum = Eigen::Vector4d::Zero();
    for (std::size_t i = 0; i < parts.size(); ++i) {
      const PartState& s = parts[i];
      if (!s.started || s.provisional) continue;
      for (std::size_t j = 0; j < kCameras; ++j) {
        const Eigen::Matrix4d& m = s.light_info[j];
        const double n = m(0, 0);
        if (n < 50) continue;
        const Eigen::Matrix3d spread =
            (m.bottomRightCorner<3, 3>() - m.block<3, 1>(1, 0) * m.block<1, 3>(0, 1) / n) / n;
        if (Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(spread).eigenvalues()[0] <
            o.light_min_spread * o.light_min_spread)
          continue;
        const Eigen::Vector4d fit = m.ldlt().solve(s.light_rhs[j]);
        const double total = fit[0] + fit.tail<3>().norm();
        if (!fit.allFinite() || !(total > 0)) continue;
        sum += n * fit / total;
        weight += n;
      }
    }
    if (weight <= 0) return;
    sum /= weight;
    const double diffuse = sum.tail<3>().norm();
    if (!(diffuse > 0.05)) return;
    render::Shading next = shading;
    next.light_direction = sum.tail<3>() / diffuse;
    next.ambient = std::clamp(sum[0], 0.0, 1.0);
    next.diffuse = std::min(diffuse, 2.0);
    next.specular = 0;
    double now = 0, then = 0;
    for (std::size_t i = 0; i < parts.size(); ++i) {
      const PartState& s = parts[i];
      if (!s.started || s.provisional) continue;
      for (std::size_t j = 0; j < kCameras; ++j) {
        if (s.light_info[j](0, 0) < 50) continue;
        now += unexplained(s, j, as_light(shading, static_cast<int>(i), static_cast<int>(j)));
        then += unexplained(s, j, as_light(next, static_cast<int>(i), static_cast<int>(j)));
      }
    }
    if (!(then < 0.7 * now && now - then > 1e-4 * weight)) return;
    const Eigen::Vector3d l0 = towards_light(shading, -Eigen::Vector3d::UnitZ());
    const double turned = std::acos(std::clamp(l0.dot(next.light_direction), -1.0, 1.0));
    if (turned < o.light_change_rad && std::abs(next.ambient - shading.ambient) < 0.02) return;
    for (std::size_t i = 0; i < parts.size(); ++i) {
      PartState& s = parts[i];
      for (std::size_t j = 0; j < kCameras; ++j) {
        for (std::size_t r = 0; r < s.gain[j].size(); ++r) {
          Map& g = s.gain[j][r];
          if (!std::isfinite(g[0]) || g[0] <= 0) continue;
          const auto [n, view] =
              facing(static_cast<int>(i), static_cast<int>(r), static_cast<int>(j),
                     static_cast<int>(i) == tracked ? x : s.pose);
          const double after = shade(next, n, view);
          if (after > 1e-3) g[0] = static_cast<float>(g[0] * shade(shading, n, view) / after);
        }
        for (Template& t : s.templates[j]) t.valid = false;
      }
    }
    set_shading(next);
  }

  View& view(int j, int l) {
    return views[static_cast<std::size_t>(j)][static_cast<std::size_t>(l)];
  }

  // The template of part i in camera j at pyramid level l, rendered at `x`
  // (Σ_L): intensity and depth per pixel as the camera would integrate them,
  // with what the camera shows where the part is not, and its points (the
  // strongest gradients on the part). Steps below, in order.
  void render_template(int i, int j, int l, const Eigen::Isometry3d& x) {
    PartState& s = parts[static_cast<std::size_t>(i)];
    Template& t = s.templates[static_cast<std::size_t>(j)][static_cast<std::size_t>(l)];
    const View& v = view(j, l);
    t.points.clear();
    t.rendered_at = x;
    t.valid = true;
    const Eigen::Isometry3d camera_T_part = e[static_cast<std::size_t>(j)] * x;
    const std::optional<render::Window> win = template_window(s, v, camera_T_part);
    if (!win) return;
    const bool others = render_area_averages(i, j, l, *win, camera_T_part, x, t);
    const cv::Mat& image = raw[static_cast<std::size_t>(j)][static_cast<std::size_t>(l)];
    const GreyMap other_grey_map = others ? map_other_parts(image, *win) : GreyMap{};
    fill_off_the_part(image, *win, other_grey_map);
    if (o.smoothing_sigma > 0)
      cv::GaussianBlur(intensity, intensity, cv::Size(), o.smoothing_sigma, 0,
                       cv::BORDER_REPLICATE);
    cv::Sobel(intensity, tgrad_x, CV_32F, 1, 0, 3, 0.125);
    cv::Sobel(intensity, tgrad_y, CV_32F, 0, 1, 3, 0.125);
    pick_points(v, *win, camera_T_part, t);
  }

  // The part's projected bounding box with a margin, clipped to the image;
  // none when the part is behind or at the camera, or out of the image.
  static std::optional<render::Window> template_window(const PartState& s, const View& v,
                                                       const Eigen::Isometry3d& camera_T_part) {
    constexpr double kNearestM = 0.03;
    constexpr int kMarginPx = 3, kMinSizePx = 4;
    double u_min = 1e9, v_min = 1e9, u_max = -1e9, v_max = -1e9;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner =
          camera_T_part *
          s.bounds.corner(static_cast<Eigen::AlignedBox3f::CornerType>(c)).cast<double>();
      if (corner.z() < kNearestM) return std::nullopt;
      const Eigen::Vector2d pixel = v.k.project(corner);
      u_min = std::min(u_min, pixel.x()), v_min = std::min(v_min, pixel.y());
      u_max = std::max(u_max, pixel.x()), v_max = std::max(v_max, pixel.y());
    }
    const int left = std::max(0, static_cast<int>(std::floor(u_min)) - kMarginPx);
    const int top = std::max(0, static_cast<int>(std::floor(v_min)) - kMarginPx);
    const int right = std::min(v.k.width, static_cast<int>(std::ceil(u_max)) + kMarginPx + 1);
    const int bottom = std::min(v.k.height, static_cast<int>(std::ceil(v_max)) + kMarginPx + 1);
    if (right - left < kMinSizePx || bottom - top < kMinSizePx) return std::nullopt;
    return render::Window{left, top, right - left, bottom - top};
  }

  // Renders the window at template_supersample² samples per pixel and area-
  // averages them: `intensity` (this part's render, its learned appearance
  // applied), `coverage` by the part, `depth` where covered (a sum, divided
  // out in fill_off_the_part). The other started parts are drawn at their
  // estimates too: where one is in front, this part is hidden, and those
  // samples are not its; their own render goes to other_grey / other_cov.
  // True when there are other parts.
  bool render_area_averages(int i, int j, int l, const render::Window& win,
                            const Eigen::Isometry3d& camera_T_part, const Eigen::Isometry3d& x,
                            Template& t) {
    View& v = view(j, l);
    const int supersample = o.template_supersample;
    scene.clear();
    scene.push_back({i, camera_T_part});
    t.others_at.clear();
    for (std::size_t k = 0; k < parts.size(); ++k) {
      if (static_cast<int>(k) == i || !parts[k].started) continue;
      scene.push_back({static_cast<int>(k), e[static_cast<std::size_t>(j)] * parts[k].pose});
      t.others_at.push_back(parts[k].pose);
    }
    v.renderer->render(scene, {win.x0 * supersample, win.y0 * supersample, win.width * supersample,
                               win.height * supersample});
    ++renders;
    v.renderer->read_intensity(fine_grey);
    v.renderer->read_depth(fine_depth);
    v.renderer->read_mask(fine_ids);
    const cv::Size size(win.width, win.height);
    cv::compare(fine_ids, cv::Scalar(i + 1), fine_mask, cv::CMP_EQ);
    cv::bitwise_not(fine_mask, not_mask);
    const bool others = scene.size() > 1;
    if (others) {  // samples on another part count as off this one
      cv::compare(fine_ids, cv::Scalar(0), other_mask, cv::CMP_GT);
      other_mask.setTo(0, fine_mask);
      cv::bitwise_and(fine_grey, other_mask, other_fine);
      other_fine.convertTo(fine_f, CV_32F);
      if (o.learn_appearance) {  // the other parts as their own appearance says
        v.renderer->read_faces(fine_faces);
        map_others(i, j, l, win);
      }
      cv::resize(fine_f, other_grey, size, 0, 0, cv::INTER_AREA);  // sum / supersample²
      other_mask.convertTo(fine_f, CV_32F, 1.0 / 255);
      cv::resize(fine_f, other_cov, size, 0, 0, cv::INTER_AREA);
      fine_grey.setTo(0, not_mask);
      fine_depth.setTo(0, not_mask);
    }
    fine_mask.convertTo(fine_cov, CV_32F, 1.0 / 255);
    cv::resize(fine_cov, coverage, size, 0, 0, cv::INTER_AREA);
    fine_grey.convertTo(fine_f, CV_32F);
    if (o.learn_appearance) {
      if (!others) v.renderer->read_faces(fine_faces);
      apply_appearance(i, j, l, win, x);
    }
    cv::resize(fine_f, intensity, size, 0, 0, cv::INTER_AREA);
    cv::resize(fine_depth, depth, size, 0, 0, cv::INTER_AREA);
    return others;
  }

  // Render grey levels to image grey levels: image = gain · render + offset.
  struct GreyMap {
    double gain = 0, offset = 0;
    bool valid = false;
  };

  // The other parts' render mapped to the image's grey levels, a line fitted
  // where a pixel is wholly on another part: it says what is behind a
  // silhouette pixel where that is another part (beside the jack, the plug's
  // silhouette pixels were 5-10 grey levels off when guessed from their
  // neighbours, and pulled its pose 0.03-0.05 deg off).
  GreyMap map_other_parts(const cv::Mat& image, const render::Window& win) const {
    constexpr double kMinPixels = 20;
    double n = 0, sum_render = 0, sum_image = 0, sum_rr = 0, sum_ri = 0;
    for (int y = 0; y < win.height; ++y) {
      const float* cover_row = other_cov.ptr<float>(y);
      const float* render_row = other_grey.ptr<float>(y);
      const float* image_row = image.ptr<float>(y + win.y0) + win.x0;
      for (int q = 0; q < win.width; ++q) {
        if (cover_row[q] < 1) continue;
        const float r = render_row[q], m = image_row[q];
        n += 1, sum_render += r, sum_image += m, sum_rr += r * r, sum_ri += r * m;
      }
    }
    GreyMap map;
    const double render_variance = sum_rr - sum_render * sum_render / std::max(n, 1.0);
    if (n >= kMinPixels && render_variance > n) {  // enough pixels and contrast (σ > 1 grey level)
      map.gain = (sum_ri - sum_render * sum_image / n) / render_variance;
      map.offset = (sum_image - map.gain * sum_render) / n;
      map.valid = map.gain > 0.5 && map.gain < 2;
    }
    return map;
  }

  // Off the part, the template shows what the camera shows there (the render
  // is black): the image where no sample hit the part. A silhouette pixel's
  // own image value already holds part of the part: the rest of it is the
  // other parts' mapped render where they cover it, and elsewhere the mean of
  // its neighbours wholly off all parts (or off this one). Depth becomes the
  // covered samples' mean.
  void fill_off_the_part(const cv::Mat& image, const render::Window& win, const GreyMap& other) {
    for (int y = 0; y < win.height; ++y) {
      float* template_row = intensity.ptr<float>(y);
      float* depth_row = depth.ptr<float>(y);
      const float* cover_row = coverage.ptr<float>(y);
      const float* image_row = image.ptr<float>(y + win.y0) + win.x0;
      for (int q = 0; q < win.width; ++q) {
        const float cover = cover_row[q];
        if (cover >= 1) continue;
        depth_row[q] = cover > 0 ? depth_row[q] / cover : 0;
        if (cover <= 0) {
          template_row[q] += image_row[q];
          continue;
        }
        const float other_cover = other.valid ? other_cov.at<float>(y, q) : 0.0f;
        const float rest = std::max(0.0f, 1 - cover - other_cover);
        template_row[q] += rest * background_near(image, win, y, q, other.valid, image_row[q]);
        if (other_cover > 0)
          template_row[q] += static_cast<float>(other.gain) * other_grey.at<float>(y, q) +
                             static_cast<float>(other.offset) * other_cover;
      }
    }
  }

  // The mean image value of the 8-neighbours of window pixel (y, q) that are
  // wholly off this part, preferring those also off the other parts
  // (`off_others`); `own` where there are none.
  float background_near(const cv::Mat& image, const render::Window& win, int y, int q,
                        bool off_others, float own) const {
    float sum = 0, sum_free = 0;
    int n = 0, n_free = 0;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const int yy = y + dy, xx = q + dx;
        if (yy < 0 || xx < 0 || yy >= win.height || xx >= win.width) continue;
        if (coverage.at<float>(yy, xx) > 0) continue;
        const float b = image.at<float>(yy + win.y0, xx + win.x0);
        sum += b, ++n;
        if (off_others && other_cov.at<float>(yy, xx) <= 0) sum_free += b, ++n_free;
      }
    }
    if (n_free > 0) return sum_free / static_cast<float>(n_free);
    if (n > 0) return sum / static_cast<float>(n);
    return own;
  }

  // One candidate per cell of cell_px: the strongest template gradient on a
  // pixel mostly on the part; at most max_points of them, evenly spread,
  // back-projected into the part's frame at their depth.
  void pick_points(const View& v, const render::Window& win, const Eigen::Isometry3d& camera_T_part,
                   Template& t) {
    candidates.clear();
    const int cell = o.cell_px;
    for (int cy = 0; cy < win.height; cy += cell) {
      for (int cx = 0; cx < win.width; cx += cell) {
        Candidate best{0, -1, -1};
        for (int y = cy; y < std::min(cy + cell, win.height); ++y) {
          for (int xx = cx; xx < std::min(cx + cell, win.width); ++xx) {
            if (coverage.at<float>(y, xx) < 0.5f || depth.at<float>(y, xx) <= 0) continue;
            const float gx = tgrad_x.at<float>(y, xx), gy = tgrad_y.at<float>(y, xx);
            const float magnitude = std::sqrt(gx * gx + gy * gy);
            if (magnitude > best.magnitude) best = {magnitude, xx, y};
          }
        }
        if (best.x >= 0 && best.magnitude >= o.min_gradient) candidates.push_back(best);
      }
    }
    const std::size_t n = candidates.size();
    const std::size_t keep = std::min(n, static_cast<std::size_t>(o.max_points));
    const Eigen::Isometry3d part_T_camera = camera_T_part.inverse();
    for (std::size_t q = 0; q < keep; ++q) {
      const Candidate& c = candidates[q * n / keep];
      const double z = depth.at<float>(c.y, c.x);
      const double u = c.x + win.x0, w = c.y + win.y0;
      const Eigen::Vector3d in_camera((u - v.k.cx) * z / v.k.fx, (w - v.k.cy) * z / v.k.fy, z);
      t.points.push_back(
          {(part_T_camera * in_camera).cast<float>(), intensity.at<float>(c.y, c.x)});
    }
  }

  // True when another part has moved since template `t` of part i was
  // rendered (or started since): what hides part i has changed.
  bool others_moved(int i, const Template& t) const {
    std::size_t n = 0;
    for (std::size_t k = 0; k < parts.size(); ++k) {
      if (static_cast<int>(k) == i || !parts[k].started) continue;
      if (n >= t.others_at.size() ||
          moved(parts[k].pose, t.others_at[n], o.refresh_translation_m, o.refresh_rotation_rad))
        return true;
      ++n;
    }
    return n != t.others_at.size();
  }

  void ensure_templates(int i, int l, const Eigen::Isometry3d& x) {
    PartState& s = parts[static_cast<std::size_t>(i)];
    for (int j = 0; j < kCameras; ++j) {
      const Template& t = s.templates[static_cast<std::size_t>(j)][static_cast<std::size_t>(l)];
      if (!t.valid || moved(x, t.rendered_at, o.refresh_translation_m, o.refresh_rotation_rad) ||
          others_moved(i, t))
        render_template(i, j, l, x);
    }
  }

  // Residuals and Jacobians of every template point at pose x; σ per camera
  // from the MAD unless `sigma_in` gives it; then the weighted system.
  void evaluate(int i, int l, const Eigen::Isometry3d& x, const std::array<double, 2>& a,
                const std::array<double, 2>& b, const std::array<double, 2>* sigma_in, Eval& out) {
    PartState& s = parts[static_cast<std::size_t>(i)];
    residuals.clear();
    out = Eval{};
    for (int j = 0; j < kCameras; ++j) {
      const Template& t = s.templates[static_cast<std::size_t>(j)][static_cast<std::size_t>(l)];
      const View& v = view(j, l);
      const cv::Mat& img = pyramid[static_cast<std::size_t>(j)][static_cast<std::size_t>(l)];
      const Eigen::Isometry3d xj = e[static_cast<std::size_t>(j)] * x;
      const Eigen::Matrix3f re = e[static_cast<std::size_t>(j)].linear().cast<float>();
      const Eigen::Matrix3f rl = x.linear().cast<float>();
      const Eigen::Vector3f tl = x.translation().cast<float>();
      const Eigen::Matrix3f rj = xj.linear().cast<float>();
      const Eigen::Vector3f tj = xj.translation().cast<float>();
      const auto fx = static_cast<float>(v.k.fx), fy = static_cast<float>(v.k.fy);
      const auto cx = static_cast<float>(v.k.cx), cy = static_cast<float>(v.k.cy);
      const float xmax = static_cast<float>(img.cols) - 2.001f;
      const float ymax = static_cast<float>(img.rows) - 2.001f;
      out.total += static_cast<int>(t.points.size());
      const auto aj = static_cast<float>(a[static_cast<std::size_t>(j)]);
      const auto bj = static_cast<float>(b[static_cast<std::size_t>(j)]);
      for (const TemplatePoint& p : t.points) {
        const Eigen::Vector3f ql = rl * p.p + tl;
        const Eigen::Vector3f q = rj * p.p + tj;
        if (q.z() <= 0.01f) continue;
        const float iz = 1.0f / q.z();
        const float u = fx * q.x() * iz + cx, w = fy * q.y() * iz + cy;
        if (!(u >= 1.0f && w >= 1.0f && u <= xmax && w <= ymax)) continue;
        const float i0 = sample(img, u, w);
        const float gx = 0.5f * (sample(img, u + 1, w) - sample(img, u - 1, w));
        const float gy = 0.5f * (sample(img, u, w + 1) - sample(img, u, w - 1));
        // ∇I · ∂π/∂Q, then through R_E into the left frame, then [I | −[Q_L]ₓ].
        const Eigen::Vector3f dq(gx * fx * iz, gy * fy * iz,
                                 -(gx * fx * q.x() + gy * fy * q.y()) * iz * iz);
        const Eigen::Vector3f jv = re.transpose() * dq;
        const Eigen::Vector3f jw = ql.cross(jv);
        Residual r;
        r.r = i0 - (aj * p.t + bj);
        r.t = p.t;
        r.j << jv, jw;
        r.camera = j;
        residuals.push_back(r);
      }
    }
    out.valid = static_cast<int>(residuals.size());
    for (int j = 0; j < kCameras; ++j) {
      double n = 0, st = 0, si = 0, stt = 0, sii = 0, sti = 0;
      const double aj = a[static_cast<std::size_t>(j)], bj = b[static_cast<std::size_t>(j)];
      for (const Residual& r : residuals) {
        if (r.camera != j) continue;
        const double t = r.t, im = r.r + aj * r.t + bj;
        n += 1, st += t, si += im, stt += t * t, sii += im * im, sti += t * im;
      }
      const double vt = stt - st * st / std::max(n, 1.0), vi = sii - si * si / std::max(n, 1.0);
      out.correlation[static_cast<std::size_t>(j)] =
          n > 10 && vt > 0 && vi > 0 ? (sti - st * si / n) / std::sqrt(vt * vi) : 0.0;
    }
    for (int j = 0; j < kCameras; ++j) {
      if (sigma_in) {
        out.sigma[static_cast<std::size_t>(j)] = (*sigma_in)[static_cast<std::size_t>(j)];
        continue;
      }
      abs_r.clear();
      for (const Residual& r : residuals)
        if (r.camera == j) abs_r.push_back(std::abs(r.r));
      double sigma = o.min_sigma * 10;  // no points: a neutral scale
      if (!abs_r.empty()) {
        auto mid = abs_r.begin() + static_cast<std::ptrdiff_t>(abs_r.size() / 2);
        std::nth_element(abs_r.begin(), mid, abs_r.end());
        sigma = std::max(o.min_sigma, 1.4826 * *mid);
      }
      out.sigma[static_cast<std::size_t>(j)] = sigma;
    }
    const double c_units = o.tukey_c;
    std::array<double, 2> inv_var{}, c{};
    for (std::size_t j = 0; j < 2; ++j) {
      inv_var[j] = 1.0 / (out.sigma[j] * out.sigma[j]);
      c[j] = c_units * out.sigma[j];
    }
    double cost = 0;
    for (const Residual& r : residuals) {
      const auto j = static_cast<std::size_t>(r.camera);
      const double u = r.r / c[j];
      const double cc6 = c[j] * c[j] / 6;
      if (std::abs(u) >= 1) {
        cost += inv_var[j] * cc6;
        continue;
      }
      ++out.inliers;
      const double one = 1 - u * u;
      cost += inv_var[j] * cc6 * (1 - one * one * one);
      const double w = inv_var[j] * one * one;
      double jac[kParams] = {r.j[0], r.j[1], r.j[2], r.j[3], r.j[4], r.j[5], 0, 0, 0, 0};
      if (o.photometric) {
        jac[6 + 2 * j] = -r.t;
        jac[7 + 2 * j] = -1;
      }
      for (int m = 0; m < kParams; ++m) {
        if (jac[m] == 0) continue;
        const double wm = w * jac[m];
        for (int n = m; n < kParams; ++n) out.h(m, n) += wm * jac[n];
        out.g(m) += wm * r.r;
      }
    }
    // Points outside the image cost as much as an outlier, so that the cost
    // stays comparable when the set of points in view changes.
    for (int j = 0; j < kCameras; ++j) {
      const Template& t = s.templates[static_cast<std::size_t>(j)][static_cast<std::size_t>(l)];
      int in_view = 0;
      for (const Residual& r : residuals) in_view += r.camera == j ? 1 : 0;
      const auto jj = static_cast<std::size_t>(j);
      cost += static_cast<double>(static_cast<int>(t.points.size()) - in_view) * inv_var[jj] *
              c[jj] * c[jj] / 6;
    }
    out.h.triangularView<Eigen::StrictlyLower>() = out.h.transpose();
    out.cost = cost;
  }

  // Levenberg-Marquardt on one level from x; returns iterations.
  int refine(int i, int l, Eigen::Isometry3d& x, Eval& last) {
    PartState& s = parts[static_cast<std::size_t>(i)];
    ensure_level(l);
    ensure_templates(i, l, x);
    Eval cur, next;
    auto& sa = s.a[static_cast<std::size_t>(l)];
    auto& sb = s.b[static_cast<std::size_t>(l)];
    evaluate(i, l, x, sa, sb, nullptr, cur);
    const std::array<double, 2> sigma = cur.sigma;
    double lambda = 1e-3;
    int it = 0;
    for (; it < o.max_iterations && cur.inliers >= 6; ++it) {
      Mat10 a = cur.h;
      for (int k = 0; k < kParams; ++k) a(k, k) += lambda * cur.h(k, k) + 1e-9;
      if (!o.photometric) a.bottomRightCorner<4, 4>() += Eigen::Matrix4d::Identity();
      const Vec10 delta = a.ldlt().solve(-cur.g);
      if (!delta.allFinite()) break;
      const Eigen::Isometry3d xn = exp_update(delta.head<6>()) * x;
      std::array<double, 2> an = sa, bn = sb;
      if (o.photometric) {
        for (int j = 0; j < 2; ++j) {
          an[static_cast<std::size_t>(j)] += delta(6 + 2 * j);
          bn[static_cast<std::size_t>(j)] += delta(7 + 2 * j);
        }
      }
      evaluate(i, l, xn, an, bn, &sigma, next);
      if (next.cost < cur.cost) {
        const bool small_gain = cur.cost - next.cost < 1e-6 * cur.cost;
        const Vec6 d = delta.head<6>();
        const bool small_step =
            d.dot(cur.h.topLeftCorner<6, 6>() * d) < o.stop_step_std * o.stop_step_std;
        x = xn;
        sa = an;
        sb = bn;
        cur = next;
        lambda = std::max(1e-7, lambda / 4);
        if (small_gain || small_step) {
          ++it;
          cur.converged = true;
          break;
        }
      } else {
        lambda *= 8;
        if (lambda > 1e4) {
          ++it;
          cur.converged = true;
          break;
        }
      }
    }
    last = cur;
    return it;
  }

  // Level 0 now; coarser levels only when a frame needs them (ensure_level).
  void build_pyramids(const cv::Mat& left, const cv::Mat& right) {
    for (int j = 0; j < kCameras; ++j) {
      const cv::Mat& img = j == 0 ? left : right;
      const camera::Intrinsics& k = j == 0 ? rig.left : rig.right;
      if (img.type() != CV_8UC1 || img.cols != k.width || img.rows != k.height)
        throw std::invalid_argument("ours: expected 8-bit grey images of the calibration's size");
      raw[static_cast<std::size_t>(j)].resize(static_cast<std::size_t>(o.levels));
      pyramid[static_cast<std::size_t>(j)].resize(static_cast<std::size_t>(o.levels));
      img.convertTo(raw[static_cast<std::size_t>(j)][0], CV_32F);
    }
    levels_built = 0;
    ensure_level(0);
  }

  void ensure_level(int level) {
    for (; levels_built <= level; ++levels_built) {
      const auto l = static_cast<std::size_t>(levels_built);
      for (std::size_t j = 0; j < kCameras; ++j) {
        auto& r = raw[j];
        auto& p = pyramid[j];
        if (l > 0) cv::pyrDown(r[l - 1], r[l]);
        if (o.smoothing_sigma > 0) {
          cv::GaussianBlur(r[l], p[l], cv::Size(), o.smoothing_sigma, 0, cv::BORDER_REPLICATE);
        } else {
          r[l].copyTo(p[l]);
        }
      }
    }
  }

  // Grid search around the last good pose on the coarsest level, and around
  // where the part last stood still when that is elsewhere: a part that left
  // the view fast was last seen far along its way out, and comes back to
  // where it stood (its fixture) as often as to where it was lost.
  Eigen::Isometry3d search(int i) {
    PartState& s = parts[static_cast<std::size_t>(i)];
    const int l = o.levels - 1;
    ensure_level(l);
    ensure_templates(i, l, s.last_good);
    const std::array<double, 2> sigma{10, 10};
    Eval e_c;
    double best = 1e300;
    Eigen::Isometry3d best_x = s.last_good;
    const int n = static_cast<int>(std::round(o.search_radius_m / o.search_step_m));
    // The best few positions, each then turned about the camera's axes.
    constexpr std::size_t kKeep = 4;
    std::array<std::pair<double, Eigen::Isometry3d>, kKeep> kept;
    kept.fill({1e300, s.last_good});
    const auto consider = [&](const Eigen::Isometry3d& x, bool keep) {
      evaluate(i, l, x, {1, 1}, {0, 0}, &sigma, e_c);
      if (e_c.total == 0 || e_c.valid < o.min_valid_fraction * e_c.total) return;
      if (e_c.cost < best) {
        best = e_c.cost;
        best_x = x;
      }
      if (!keep || e_c.cost >= kept.back().first) return;
      kept.back() = {e_c.cost, x};
      std::sort(kept.begin(), kept.end(),
                [](const auto& a, const auto& b) { return a.first < b.first; });
    };
    std::array<const Eigen::Isometry3d*, 2> centres{&s.last_good, nullptr};
    if (s.has_rest && moved(s.rest, s.last_good, o.search_radius_m / 2, 1e9)) centres[1] = &s.rest;
    for (const Eigen::Isometry3d* centre : centres) {
      if (centre == nullptr) continue;
      for (int dy = -n; dy <= n; ++dy) {
        for (int dx = -n; dx <= n; ++dx) {
          Eigen::Isometry3d x = *centre;
          x.translation() += Eigen::Vector3d(dx * o.search_step_m, dy * o.search_step_m, 0);
          consider(x, true);
        }
      }
    }
    const double step =
        o.search_rotation_steps > 0 ? o.search_rotation_rad / o.search_rotation_steps : 0;
    for (const auto& [cost, at] : kept) {
      if (cost >= 1e300) continue;
      for (int axis = 0; axis < 3; ++axis) {
        for (int k = -o.search_rotation_steps; k <= o.search_rotation_steps; ++k) {
          if (k == 0) continue;
          Eigen::Isometry3d x = at;
          x.linear() = Eigen::AngleAxisd(k * step, Eigen::Vector3d::Unit(axis)).toRotationMatrix() *
                       at.linear();
          consider(x, false);
        }
      }
    }
    return best_x;
  }

  // One frame of part i: from where it should be, fit, judge, remember.
  void track_part(int i, PartEstimate& out) {
    PartState& s = parts[static_cast<std::size_t>(i)];
    renders = 0;
    const bool searched = s.lost;
    Eigen::Isometry3d x = start_pose(i);
    Eval last;
    bool fine_ok = false;
    int iterations = fit(i, searched, x, last, fine_ok);
    iterations += learn_first_look(i, x, last);
    iterations += rerender_at_result(i, fine_ok, x, last);
    const Verdict verdict = judge(i, x, out);
    out.iterations = iterations;
    out.renders = renders;
    remember(i, x, verdict);
    out.tracked = verdict.tracked;
    out.camera_T_part = s.pose;
  }

  // Where the fit starts: the re-initialisation search for a lost part, else
  // the last pose (moved by predict_motion()), or its constant-velocity
  // extrapolation where `predict` is on.
  Eigen::Isometry3d start_pose(int i) {
    PartState& s = parts[static_cast<std::size_t>(i)];
    if (s.lost) {
      const Eigen::Isometry3d found = search(i);
      s.reset_photometric(o.levels);
      return found;
    }
    if (o.predict && s.has_prev && !s.predicted) return s.pose * s.prev.inverse() * s.pose;
    return s.pose;
  }

  // The full-resolution level alone first: faster, and free of a coarse
  // level's own small bias. Coarse to fine after a re-init search, or where
  // the fine level alone did not reach a good fit (a start far off, fast
  // motion), then from the last pose again. `fine_ok`: the fine level alone
  // sufficed. Returns the iterations.
  int fit(int i, bool searched, Eigen::Isometry3d& x, Eval& last, bool& fine_ok) {
    const PartState& s = parts[static_cast<std::size_t>(i)];
    int iterations = 0;
    fine_ok = false;
    if (!searched) {
      iterations += refine(i, 0, x, last);
      // Still moving at the iteration cap: a fit stopped short may look
      // good and be wrong, so go on from where it got to.
      if (!last.converged) iterations += refine(i, 0, x, last);
      // Images the model does not match exactly (other lights, highlights)
      // never correlate as well as its own renders: coarse to fine is for a
      // fit clearly worse than this part's usual one.
      const double coarse_below =
          std::min(o.coarse_below_correlation, s.typical_correlation - 0.05);
      fine_ok = std::min(last.correlation[0], last.correlation[1]) >= coarse_below;
      if (!fine_ok) x = s.pose;
    }
    if (!fine_ok)
      for (int l = o.levels - 1; l >= 0; --l) iterations += refine(i, l, x, last);
    return iterations;
  }

  // The first good fit replaces the first look's appearance by one measured
  // at the result, and refines with it. Returns the iterations.
  int learn_first_look(int i, Eigen::Isometry3d& x, Eval& last) {
    PartState& s = parts[static_cast<std::size_t>(i)];
    if (!o.learn_appearance || !s.provisional ||
        std::min(last.correlation[0], last.correlation[1]) < o.min_correlation)
      return 0;
    for (int j = 0; j < kCameras; ++j) render_template(i, j, 0, x);
    learn(i, x, 1.0);
    s.provisional = false;
    for (int j = 0; j < kCameras; ++j) render_template(i, j, 0, x);
    return refine(i, 0, x, last);
  }

  // Templates rendered far from the result (after a coarse start) are
  // rendered again there: their off-part fill came from the wrong place. So
  // are those of a part that has come (nearly) to rest: warped from up to
  // refresh_* away, they bias the pose (0.1-0.2 deg on the plug), and at rest
  // the render is paid once rather than every frame. Returns the iterations.
  int rerender_at_result(int i, bool fine_ok, Eigen::Isometry3d& x, Eval& last) {
    const PartState& s = parts[static_cast<std::size_t>(i)];
    const bool settling =
        fine_ok && !moved(x, s.last_frame, o.refresh_translation_m / 4, o.refresh_rotation_rad / 4);
    int iterations = 0;
    for (int k = 0; (!fine_ok || settling) && k < o.final_rerenders; ++k) {
      const Template& full_left = s.templates[0][0];
      if (!moved(x, full_left.rendered_at, o.final_translation_m, o.final_rotation_rad)) break;
      for (int j = 0; j < kCameras; ++j) render_template(i, j, 0, x);
      iterations += refine(i, 0, x, last);
    }
    return iterations;
  }

  struct Verdict {
    bool tracked = false;
    bool clean = false;  // tracked with a fit as good as usual: fit to learn from
    double correlation = 0;
  };

  // The scale and covariance at the converged pose, into `out`, and whether
  // the fit counts as tracked: finite, correlated, enough valid points and
  // inliers, and certain enough.
  Verdict judge(int i, const Eigen::Isometry3d& x, PartEstimate& out) {
    const PartState& s = parts[static_cast<std::size_t>(i)];
    Eval final_eval;
    evaluate(i, 0, x, s.a[0], s.b[0], nullptr, final_eval);
    Mat10 h = final_eval.h;
    if (!o.photometric) h.bottomRightCorner<4, 4>() += Eigen::Matrix4d::Identity();
    const Mat10 cov = h.ldlt().solve(Mat10::Identity());
    out.covariance = cov.topLeftCorner<6, 6>();
    out.noise_sigma = final_eval.sigma;
    const double var_left = final_eval.sigma[0] * final_eval.sigma[0];
    const double var_right = final_eval.sigma[1] * final_eval.sigma[1];
    out.weight[0] = var_right / (var_left + var_right);  // the paper's (7), for comparison
    out.weight[1] = var_left / (var_left + var_right);
    Verdict v;
    v.correlation = std::min(final_eval.correlation[0], final_eval.correlation[1]);
    v.tracked = final_eval.total > 0 && x.matrix().allFinite() && out.covariance.allFinite() &&
                v.correlation >= o.min_correlation &&
                final_eval.valid >= o.min_valid_fraction * final_eval.total &&
                final_eval.inliers >= o.min_inlier_fraction * final_eval.valid &&
                out.position_std() <= o.max_position_std_m &&
                out.rotation_std() <= o.max_rotation_std_rad;
    // Learning from a fit worse than usual (an occluder arriving, a
    // highlight) would teach the template what hides the part.
    v.clean = v.tracked && final_eval.inliers >= 0.9 * final_eval.valid &&
              v.correlation >= s.typical_correlation - 0.02;
    return v;
  }

  // What the next frame starts from: the result if tracked (and where the
  // part last stood still), else the last good pose, lost.
  void remember(int i, const Eigen::Isometry3d& x, const Verdict& v) {
    PartState& s = parts[static_cast<std::size_t>(i)];
    if (v.tracked) {
      if (o.learn_appearance && v.clean) learn(i, x, o.appearance_rate);
      s.typical_correlation =
          s.measured ? 0.9 * s.typical_correlation + 0.1 * v.correlation : v.correlation;
      if (s.measured && !s.lost &&
          !moved(x, s.last_frame, o.refresh_translation_m, o.refresh_rotation_rad)) {
        s.rest = x;
        s.has_rest = true;
      }
      s.prev = s.last_frame;               // the last frame's result (s.pose may be predicted)
      s.has_prev = s.measured && !s.lost;  // a start pose gives no velocity
      s.measured = true;
      s.pose = x;
      s.last_good = x;
      s.lost = false;
    } else {
      s.lost = true;
      s.has_prev = false;
      s.measured = false;
      s.pose = s.last_good;
    }
    s.last_frame = s.pose;
    s.predicted = false;
  }
};

PhotometricTracker::PhotometricTracker(render::GlContext& context,
                                       const camera::StereoCalibration& rig,
                                       const std::vector<parts::Mesh>& parts,
                                       const PhotometricOptions& options)
    : impl_(std::make_unique<Impl>(context, rig, parts, options)) {}

PhotometricTracker::~PhotometricTracker() = default;

void PhotometricTracker::start(int part, const Eigen::Isometry3d& camera_T_part) {
  if (part < 0 || part >= static_cast<int>(impl_->parts.size()))
    throw std::invalid_argument("ours: unknown part " + std::to_string(part));
  PartState& s = impl_->parts[static_cast<std::size_t>(part)];
  s.started = true;
  s.lost = false;
  s.rest = camera_T_part;
  s.has_rest = true;
  s.has_prev = false;
  s.measured = false;
  s.pose = s.last_good = s.last_frame = camera_T_part;
  s.predicted = false;
  s.reset_photometric(impl_->o.levels);
  s.reset_appearance(impl_->region_count[static_cast<std::size_t>(part)]);
  for (auto& per_camera : s.templates)
    for (auto& t : per_camera) t.valid = false;
}

void PhotometricTracker::predict_motion(int part, const Eigen::Isometry3d& motion) {
  if (part < 0 || part >= static_cast<int>(impl_->parts.size())) return;
  PartState& s = impl_->parts[static_cast<std::size_t>(part)];
  if (!s.started || !motion.matrix().allFinite()) return;
  // The whole state moves with the part (a lost one's search starts there too).
  s.pose = motion * s.pose;
  s.prev = motion * s.prev;
  s.last_good = motion * s.last_good;
  s.predicted = true;
}

void PhotometricTracker::track(const cv::Mat& left, const cv::Mat& right,
                               std::vector<PartEstimate>& out) {
  impl_->ctx.require_current("PhotometricTracker::track");
  impl_->build_pyramids(left, right);
  out.resize(impl_->parts.size());
  for (std::size_t i = 0; i < impl_->parts.size(); ++i) {
    if (!impl_->parts[i].started) {
      out[i] = PartEstimate{};
      continue;
    }
    impl_->track_part(static_cast<int>(i), out[i]);
  }
}

}  // namespace vvs::estimate
