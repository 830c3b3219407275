#include "host/estimate/paper_vvs.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "host/estimate/paper_math.hpp"
#include "host/render/ssd_kernel.hpp"

namespace vvs::estimate {
namespace {

constexpr int kCameras = 2;

Eigen::Matrix3d small_rotation(const Eigen::Vector3d& w) {
  if (w.norm() == 0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
}

}  // namespace

struct PaperVvs::Impl {
  render::GlContext& ctx;
  camera::StereoCalibration rig;
  PaperOptions o;
  std::array<Eigen::Isometry3d, kCameras> e;
  std::array<std::unique_ptr<render::PartRenderer>, kCameras> renderer;
  std::array<std::unique_ptr<render::GpuImage>, kCameras> image;
  std::unique_ptr<render::SsdKernel> ssd;
  std::vector<Eigen::AlignedBox3f> bounds;
  std::vector<Eigen::Isometry3d> pose;
  std::vector<bool> started;
  std::vector<double> eta_t, eta_r;
  std::array<cv::Mat, kCameras> previous;
  std::vector<Eigen::Isometry3d> hyp;  // the batch
  render::SsdResult result;

  Impl(render::GlContext& c, const camera::StereoCalibration& r, const std::vector<parts::Mesh>& m,
       const PaperOptions& opt)
      : ctx(c), rig(r), o(opt) {
    if (o.mode != "wls" && o.mode != "hybrid" && o.mode != "hybrid-lsq")
      throw std::invalid_argument("paper: mode must be wls, hybrid or hybrid-lsq");
    if (o.max_iterations < 1 || !(o.h_t > 0) || !(o.h_r > 0) || !(o.eta_t > 0) || !(o.eta_r > 0))
      throw std::invalid_argument("paper: iterations, steps and step sizes must be positive");
    e[0] = Eigen::Isometry3d::Identity();
    e[1] = rig.right_T_left;
    for (int j = 0; j < kCameras; ++j) {
      const camera::Intrinsics& k = j == 0 ? rig.left : rig.right;
      renderer[static_cast<std::size_t>(j)] = std::make_unique<render::PartRenderer>(ctx, k);
      for (const auto& mesh : m) renderer[static_cast<std::size_t>(j)]->add_part(mesh);
      image[static_cast<std::size_t>(j)] =
          std::make_unique<render::GpuImage>(ctx, k.width, k.height);
    }
    ssd = std::make_unique<render::SsdKernel>(ctx, std::max(rig.left.width, rig.right.width),
                                              std::max(rig.left.height, rig.right.height));
    for (const auto& mesh : m) bounds.push_back(mesh.bounds);
    pose.assign(m.size(), Eigen::Isometry3d::Identity());
    started.assign(m.size(), false);
    eta_t.assign(m.size(), o.eta_t);
    eta_r.assign(m.size(), o.eta_r);
  }

  // The part's projected bounding box plus a margin, in camera j.
  render::Window window(int i, int j, const Eigen::Isometry3d& x) const {
    const camera::Intrinsics& k = j == 0 ? rig.left : rig.right;
    double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d p = e[static_cast<std::size_t>(j)] * x *
                                bounds[static_cast<std::size_t>(i)]
                                    .corner(static_cast<Eigen::AlignedBox3f::CornerType>(c))
                                    .cast<double>();
      if (p.z() < 0.03) return {0, 0, k.width, k.height};
      const Eigen::Vector2d u = k.project(p);
      x0 = std::min(x0, u.x()), y0 = std::min(y0, u.y());
      x1 = std::max(x1, u.x()), y1 = std::max(y1, u.y());
    }
    const int m = o.roi_margin_px;
    const int wx0 = std::clamp(static_cast<int>(x0) - m, 0, k.width - 1);
    const int wy0 = std::clamp(static_cast<int>(y0) - m, 0, k.height - 1);
    const int wx1 = std::clamp(static_cast<int>(x1) + m, wx0 + 1, k.width);
    const int wy1 = std::clamp(static_cast<int>(y1) + m, wy0 + 1, k.height);
    return {wx0, wy0, wx1 - wx0, wy1 - wy0};
  }

  // Mean SSD of every hypothesis in camera j (a large value where the part
  // has no pixels in view).
  void costs(int i, int j, std::array<double, 16>& f) {
    render::PartRenderer& r = *renderer[static_cast<std::size_t>(j)];
    std::vector<Eigen::Isometry3d> poses = hyp;
    for (auto& p : poses) p = e[static_cast<std::size_t>(j)] * p;
    r.render_batch(i, poses, window(i, j, hyp[0]));
    ssd->run(r, *image[static_cast<std::size_t>(j)], i, result);
    for (int k = 0; k < result.layers; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      f[kk] = result.pixels[kk] > 20 ? result.ssd[kk] / result.pixels[kk] : 1e6;
    }
  }

  using Costs = std::array<double, 16>;  // per hypothesis of the batch

  // The batch: the pose `x`, then ± steps (WLS: x y z α β γ in Σ_L; hybrid:
  // x y in Σ_L, x y in Σ_R, α β γ).
  void push_hypotheses(const Eigen::Isometry3d& x, bool hybrid) {
    hyp.assign(1, x);
    const auto push_t = [&](const Eigen::Vector3d& d) {
      for (double s : {1.0, -1.0}) {
        Eigen::Isometry3d p = x;
        p.translation() += s * o.h_t * d;
        hyp.push_back(p);
      }
    };
    if (!hybrid) {
      for (int a = 0; a < 3; ++a) push_t(Eigen::Vector3d::Unit(a));
    } else {
      const Eigen::Matrix3d left_R_right = rig.left_T_right.linear();
      push_t(Eigen::Vector3d::UnitX());
      push_t(Eigen::Vector3d::UnitY());
      push_t(left_R_right * Eigen::Vector3d::UnitX());
      push_t(left_R_right * Eigen::Vector3d::UnitY());
    }
    for (int a = 0; a < 3; ++a) {
      for (double s : {1.0, -1.0}) {
        Eigen::Isometry3d p = x;
        p.linear() = small_rotation(s * o.h_r * Eigen::Vector3d::Unit(a)) * x.linear();
        hyp.push_back(p);
      }
    }
  }

  // The central difference of the weighted cost over hypotheses `plus`, `plus + 1`.
  static double slope(const Costs& f, std::size_t plus, double h) {
    return (f[plus] - f[plus + 1]) / (2 * h);
  }

  struct TranslationStep {
    Eigen::Vector3d next, step;  // the new position, and how far it is from the last
  };

  // WLS, (5): a gradient step on the weighted cost.
  TranslationStep wls_translation(const Eigen::Vector3d& p, const Costs& f, double eta) const {
    Eigen::Vector3d g;
    for (int a = 0; a < 3; ++a) g(a) = slope(f, 1 + 2 * static_cast<std::size_t>(a), o.h_t);
    const Eigen::Vector3d step = -eta * g;
    return {p + step, step};
  }

  // Hybrid: each camera moves x, y in its own frame on its own SSD (9)-(12),
  // and depth comes from the stereo geometry (13)-(14) (kept where it fails).
  TranslationStep hybrid_translation(const Eigen::Vector3d& p_left, const Costs& fl,
                                     const Costs& fr, double eta) const {
    const Eigen::Vector2d gl(slope(fl, 1, o.h_t), slope(fl, 3, o.h_t));
    const Eigen::Vector2d gr(slope(fr, 5, o.h_t), slope(fr, 7, o.h_t));
    const Eigen::Vector3d p_right = rig.right_T_left * p_left;
    const Eigen::Vector2d xy_left = p_left.head<2>() - eta * gl;
    const Eigen::Vector2d xy_right = p_right.head<2>() - eta * gr;
    const HybridDepth d = o.mode == "hybrid"
                              ? hybrid_depth_paper(rig.left_T_right, xy_left.x(), xy_left.y(),
                                                   xy_right.x(), xy_right.y())
                              : hybrid_depth_lsq(rig.left_T_right, xy_left.x(), xy_left.y(),
                                                 xy_right.x(), xy_right.y());
    const Eigen::Vector3d next(xy_left.x(), xy_left.y(), d.ok ? d.z_left : p_left.z());
    return {next, next - p_left};
  }

  // One frame of part i: steps on the weighted SSD of both cameras (weights
  // `w`, the paper's (7)) until a step is below min_step or the iteration cap.
  void track_part(int i, const std::array<double, 2>& w, PartEstimate& out) {
    const auto ii = static_cast<std::size_t>(i);
    Eigen::Isometry3d x = pose[ii], best = x;
    double best_f = 1e300;
    const bool hybrid = o.mode != "wls";
    // Each frame starts from the configured step sizes, as (5)'s η: carried over,
    // a size shrunk while converging on one frame kept the next frame's first
    // step below min_step, and the estimate stayed put while the part moved.
    eta_t[ii] = o.eta_t;
    eta_r[ii] = o.eta_r;
    int it = 0;
    for (; it < o.max_iterations; ++it) {
      push_hypotheses(x, hybrid);
      Costs fl{}, fr{}, f{};
      costs(i, 0, fl);
      costs(i, 1, fr);
      out.renders += 2 * static_cast<int>(hyp.size());
      for (std::size_t k = 0; k < hyp.size(); ++k) f[k] = w[0] * fl[k] + w[1] * fr[k];
      if (f[0] > best_f) {  // the last step made it worse: undo, smaller steps
        x = best;
        eta_t[ii] *= 0.5;
        eta_r[ii] *= 0.5;
        continue;
      }
      best = x;
      best_f = f[0];
      eta_t[ii] *= 1.1;
      eta_r[ii] *= 1.1;
      const std::size_t first_rotation = hybrid ? 9 : 7;
      Eigen::Vector3d g_r;
      for (int a = 0; a < 3; ++a)
        g_r(a) = slope(f, first_rotation + 2 * static_cast<std::size_t>(a), o.h_r);
      const TranslationStep t = hybrid ? hybrid_translation(x.translation(), fl, fr, eta_t[ii])
                                       : wls_translation(x.translation(), f, eta_t[ii]);
      x.translation() = t.next;
      const Eigen::Vector3d& step_t = t.step;
      const Eigen::Vector3d step_r = -eta_r[ii] * g_r;
      x.linear() = small_rotation(step_r) * x.linear();
      if (step_t.norm() < o.min_step_t && step_r.norm() < o.min_step_r) {
        ++it;
        break;
      }
    }
    pose[ii] = best;
    out.camera_T_part = best;
    out.iterations = it;
    out.tracked = best_f < 1e5;
  }
};

PaperVvs::PaperVvs(render::GlContext& context, const camera::StereoCalibration& rig,
                   const std::vector<parts::Mesh>& parts, const PaperOptions& options)
    : impl_(std::make_unique<Impl>(context, rig, parts, options)) {}

PaperVvs::~PaperVvs() = default;

std::string_view PaperVvs::name() const {
  return impl_->o.mode == "wls"      ? "paper-wls"
         : impl_->o.mode == "hybrid" ? "paper-hybrid"
                                     : "paper-hybrid-lsq";
}

void PaperVvs::start(int part, const Eigen::Isometry3d& camera_T_part) {
  if (part < 0 || part >= static_cast<int>(impl_->pose.size()))
    throw std::invalid_argument("paper: unknown part " + std::to_string(part));
  impl_->pose[static_cast<std::size_t>(part)] = camera_T_part;
  impl_->started[static_cast<std::size_t>(part)] = true;
}

void PaperVvs::predict_motion(int part, const Eigen::Isometry3d& motion) {
  if (part < 0 || part >= static_cast<int>(impl_->pose.size())) return;
  const auto i = static_cast<std::size_t>(part);
  if (impl_->started[i] && motion.matrix().allFinite()) impl_->pose[i] = motion * impl_->pose[i];
}

void PaperVvs::track(const cv::Mat& left, const cv::Mat& right, std::vector<PartEstimate>& out) {
  Impl& m = *impl_;
  m.ctx.require_current("PaperVvs::track");
  m.image[0]->upload(left, {});
  m.image[1]->upload(right, {});
  out.assign(m.pose.size(), PartEstimate{});
  for (std::size_t i = 0; i < m.pose.size(); ++i) {
    if (!m.started[i]) continue;
    // (8) from this and the previous frame in the part's window, then (7).
    std::array<double, 2> variance{};
    for (int j = 0; j < kCameras; ++j) {
      const render::Window w = m.window(static_cast<int>(i), j, m.pose[i]);
      const cv::Mat& now = j == 0 ? left : right;
      variance[static_cast<std::size_t>(j)] =
          m.previous[static_cast<std::size_t>(j)].empty()
              ? 0
              : noise_variance(m.previous[static_cast<std::size_t>(j)], now,
                               cv::Rect(w.x0, w.y0, w.width, w.height));
    }
    const std::array<double, 2> w = camera_weights(variance[0], variance[1]);
    out[i].weight = w;
    out[i].noise_sigma = {std::sqrt(variance[0]), std::sqrt(variance[1])};
    m.track_part(static_cast<int>(i), w, out[i]);
  }
  left.copyTo(m.previous[0]);
  right.copyTo(m.previous[1]);
}

}  // namespace vvs::estimate
