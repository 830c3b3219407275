#pragma once
// A part's velocity in Σ_L from its successive pose estimates: finite
// differences over the images' capture times, smoothed exponentially with time
// constant tau. The feed-forward of a moving ObjectF: under the proportional
// law alone the hand lags a goal moving at v by v·T/λ (9 mm, 4 deg on the
// Table II path). Pure; allocation-free.

#include <cstdint>

#include <Eigen/Geometry>

namespace vvs::pbvs {

class PartVelocity {
 public:
  explicit PartVelocity(double tau_s) : tau_s_(tau_s) {}
  // Forgets everything (a hold, a lost part: the next difference would span the gap).
  void reset() { samples_ = 0; }
  // The estimate of an image captured at capture_ns (later than the last one's;
  // an older or equal time restarts).
  void update(std::int64_t capture_ns, const Eigen::Isometry3d& left_T_part);
  // At least two estimates since the last reset.
  bool valid() const { return samples_ >= 2; }
  // valid() and faster than either bound (below both: estimation noise, not motion).
  bool moving(double min_m_s, double min_rad_s) const {
    return valid() && (v_.norm() > min_m_s || w_.norm() > min_rad_s);
  }
  std::int64_t last_capture_ns() const { return last_ns_; }
  const Eigen::Vector3d& linear() const { return v_; }   // the part's origin, m/s
  const Eigen::Vector3d& angular() const { return w_; }  // rad/s, in Σ_L
  // The part's motion over dt_s at this velocity, left-multiplied in Σ_L
  // (turning about the part's origin): identity while not valid().
  Eigen::Isometry3d motion(double dt_s) const;

 private:
  double tau_s_;
  int samples_ = 0;
  std::int64_t last_ns_ = 0;
  Eigen::Isometry3d last_ = Eigen::Isometry3d::Identity();
  Eigen::Vector3d v_ = Eigen::Vector3d::Zero(), w_ = Eigen::Vector3d::Zero();
};

}  // namespace vvs::pbvs
