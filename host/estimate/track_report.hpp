#pragma once
// Tracking results against ground truth, one way for every tracker (ours, the
// paper's, the ViSP peer): per-axis errors, their mean/max over a sequence,
// and the per-frame CSV that vvs-track and the peer benchmark write.
// Error of an estimate E against the truth G (both camera_T_part, left camera):
//   translation: E.t − G.t per axis (mm in reports);
//   rotation: the rotation vector of E.R · G.Rᵀ per axis (deg in reports).
// Pure (no I/O besides the string it returns).

#include <array>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace vvs::estimate {

struct PoseError {
  Eigen::Vector3d translation_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d rotation_rad = Eigen::Vector3d::Zero();
};

PoseError pose_error(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth);

// Mean and max of |error| per axis over the frames added, the tracked share,
// and the tracked frames that are wrong: off by more than 1 mm or 1 deg on an
// axis (a tracker should report such a pose lost).
class ErrorStats {
 public:
  void add(const PoseError& e);
  void add_lost() { ++lost_; }
  int frames() const { return n_ + lost_; }
  int tracked() const { return n_; }
  int wrong() const { return wrong_; }
  std::array<double, 6> mean_abs() const;  // x y z (m), rx ry rz (rad)
  std::array<double, 6> max_abs() const { return max_; }
  // "mean x y z mm | rx ry rz deg; max ...; tracked k/n, wrong w"
  std::string summary() const;

 private:
  int n_ = 0, lost_ = 0, wrong_ = 0;
  std::array<double, 6> sum_{}, max_{};
};

// frame,part,x_m,y_m,z_m,qw,qx,qy,qz,tracked,iterations,renders,time_ms,
// then the error columns ex_mm,ey_mm,ez_mm,erx_deg,ery_deg,erz_deg (empty
// without ground truth).
std::string track_csv_header();
std::string track_csv_line(int frame, const std::string& part, const Eigen::Isometry3d& pose,
                           bool tracked, int iterations, int renders, double time_ms,
                           const PoseError* error);

}  // namespace vvs::estimate
