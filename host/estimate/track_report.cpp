#include "host/estimate/track_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace vvs::estimate {

PoseError pose_error(const Eigen::Isometry3d& e, const Eigen::Isometry3d& g) {
  PoseError out;
  out.translation_m = e.translation() - g.translation();
  const Eigen::AngleAxisd aa(e.linear() * g.linear().transpose());
  out.rotation_rad = aa.angle() * aa.axis();
  return out;
}

void ErrorStats::add(const PoseError& e) {
  ++n_;
  if (e.translation_m.cwiseAbs().maxCoeff() > 1e-3 ||
      e.rotation_rad.cwiseAbs().maxCoeff() > std::numbers::pi / 180)
    ++wrong_;
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(i);
    sum_[k] += std::abs(e.translation_m[i]);
    sum_[k + 3] += std::abs(e.rotation_rad[i]);
    max_[k] = std::max(max_[k], std::abs(e.translation_m[i]));
    max_[k + 3] = std::max(max_[k + 3], std::abs(e.rotation_rad[i]));
  }
}

std::array<double, 6> ErrorStats::mean_abs() const {
  std::array<double, 6> m{};
  for (std::size_t i = 0; i < 6; ++i) m[i] = n_ > 0 ? sum_[i] / n_ : 0.0;
  return m;
}

std::string ErrorStats::summary() const {
  constexpr double deg = 180 / std::numbers::pi;
  const auto m = mean_abs();
  char s[320];
  std::snprintf(s, sizeof s,
                "mean %.3f %.3f %.3f mm | %.3f %.3f %.3f deg; max %.3f %.3f %.3f mm | %.3f %.3f "
                "%.3f deg; tracked %d/%d, wrong %d",
                m[0] * 1e3, m[1] * 1e3, m[2] * 1e3, m[3] * deg, m[4] * deg, m[5] * deg,
                max_[0] * 1e3, max_[1] * 1e3, max_[2] * 1e3, max_[3] * deg, max_[4] * deg,
                max_[5] * deg, n_, frames(), wrong_);
  return s;
}

std::string track_csv_header() {
  return "frame,part,x_m,y_m,z_m,qw,qx,qy,qz,tracked,iterations,renders,time_ms,ex_mm,ey_mm,"
         "ez_mm,erx_deg,ery_deg,erz_deg\n";
}

std::string track_csv_line(int frame, const std::string& part, const Eigen::Isometry3d& pose,
                           bool tracked, int iterations, int renders, double time_ms,
                           const PoseError* error) {
  constexpr double deg = 180 / std::numbers::pi;
  const Eigen::Quaterniond q(pose.linear());
  const Eigen::Vector3d t = pose.translation();
  char s[400];
  int n = std::snprintf(s, sizeof s, "%d,%s,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%d,%d,%d,%.3f",
                        frame, part.c_str(), t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z(),
                        tracked ? 1 : 0, iterations, renders, time_ms);
  if (error) {
    std::snprintf(s + n, sizeof s - static_cast<std::size_t>(n), ",%.4f,%.4f,%.4f,%.4f,%.4f,%.4f\n",
                  error->translation_m.x() * 1e3, error->translation_m.y() * 1e3,
                  error->translation_m.z() * 1e3, error->rotation_rad.x() * deg,
                  error->rotation_rad.y() * deg, error->rotation_rad.z() * deg);
  } else {
    std::snprintf(s + n, sizeof s - static_cast<std::size_t>(n), ",,,,,,\n");
  }
  return s;
}

}  // namespace vvs::estimate
