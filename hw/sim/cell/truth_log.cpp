#include "hw/sim/cell/truth_log.hpp"

#include <cerrno>
#include <cstring>
#include <numbers>
#include <stdexcept>

#include "common/units.hpp"

namespace vvs::cell {

namespace {

void pose(std::FILE* f, const Eigen::Isometry3d& x) {
  const Eigen::Vector3d p = x.translation() * 1e3;
  const Eigen::Quaterniond q(x.linear());
  std::fprintf(f, ",%.4f,%.4f,%.4f,%.9f,%.9f,%.9f,%.9f", p.x(), p.y(), p.z(), q.w(), q.x(), q.y(),
               q.z());
}
}  // namespace

TruthLog::TruthLog(const std::filesystem::path& file) {
  if (file.empty()) return;
  file_ = std::fopen(file.c_str(), "w");
  if (file_ == nullptr)
    throw std::runtime_error("cannot write " + file.string() + ": " + std::strerror(errno));
  std::fputs(
      "frame,capture_time_ns,scene_time_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,q7_deg,"
      "hand_x_mm,hand_y_mm,hand_z_mm,m_x_mm,m_y_mm,m_z_mm,m_qw,m_qx,m_qy,m_qz,"
      "f_x_mm,f_y_mm,f_z_mm,f_qw,f_qx,f_qy,f_qz,m_in_f_x_mm,m_in_f_y_mm,m_in_f_z_mm,"
      "m_in_f_roll_deg,m_in_f_pitch_deg,m_in_f_yaw_deg\n",
      file_);
}

TruthLog::~TruthLog() {
  if (file_ != nullptr) std::fclose(file_);
}

void TruthLog::write(const CellTruth& t) {
  if (file_ == nullptr) return;
  std::fprintf(file_, "%llu,%lld,%.6f", static_cast<unsigned long long>(t.frame),
               static_cast<long long>(t.capture_ns), t.scene_time_s);
  for (double q : t.joints_rad) std::fprintf(file_, ",%.5f", q * vvs::kDegPerRad);
  const Eigen::Vector3d h = t.base_T_hand.translation() * 1e3;
  std::fprintf(file_, ",%.4f,%.4f,%.4f", h.x(), h.y(), h.z());
  pose(file_, t.left_T_m);
  pose(file_, t.left_T_f);
  const Eigen::Isometry3d r = t.f_T_m();
  const Eigen::Vector3d p = r.translation() * 1e3;
  const Eigen::Vector3d a = kin::rpy_from_rotation(r.linear()) * vvs::kDegPerRad;
  std::fprintf(file_, ",%.4f,%.4f,%.4f,%.5f,%.5f,%.5f\n", p.x(), p.y(), p.z(), a.x(), a.y(), a.z());
  std::fflush(file_);
}

}  // namespace vvs::cell
