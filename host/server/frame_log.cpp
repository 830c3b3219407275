#include "host/server/frame_log.hpp"

#include <cerrno>
#include <cstring>
#include <numbers>
#include <stdexcept>

#include "common/units.hpp"
#include "host/pbvs/pbvs_law.hpp"

namespace vvs::server {

namespace {}

FrameLog::FrameLog(const std::filesystem::path& file) {
  if (file.empty()) return;
  file_ = std::fopen(file.c_str(), "w");
  if (file_ == nullptr)
    throw std::runtime_error("cannot write " + file.string() + ": " + std::strerror(errno));
  std::fputs(
      "frame,sequence_frame,capture_time_ns,mode,hold_reason,settled,T_ms,estimate_ms,"
      "latency_ms",
      file_);
  for (const char* p : {"m", "f"})
    std::fprintf(file_,
                 ",%s_x_mm,%s_y_mm,%s_z_mm,%s_roll_deg,%s_pitch_deg,%s_yaw_deg,%s_tracked,"
                 "%s_iterations,%s_position_std_mm,%s_rotation_std_deg",
                 p, p, p, p, p, p, p, p, p, p);
  std::fputs(
      ",e_x_mm,e_y_mm,e_z_mm,e_rx_deg,e_ry_deg,e_rz_deg,dp_x_mm,dp_y_mm,dp_z_mm,"
      "dw_x_deg,dw_y_deg,dw_z_deg,m_truth_error_mm,m_truth_error_deg,f_truth_error_mm,"
      "f_truth_error_deg,hand_disagreement_mm\n",
      file_);
}

FrameLog::~FrameLog() {
  if (file_ != nullptr) std::fclose(file_);
}

void FrameLog::write(const FrameRecord& r) {
  if (file_ == nullptr) return;
  std::fprintf(file_, "%llu,%d,%lld,%s,%s,%d,%.3f,%.3f,%.3f",
               static_cast<unsigned long long>(r.frame), r.sequence_frame,
               static_cast<long long>(r.capture_time_ns), r.mode, to_string(r.hold),
               r.settled ? 1 : 0, r.cycle_s * 1e3, r.estimate_s * 1e3, r.latency_s * 1e3);
  for (const auto* e : r.parts) {
    if (e == nullptr) {
      std::fputs(",,,,,,,,,,", file_);
      continue;
    }
    const Eigen::Vector3d p = e->camera_T_part.translation() * 1e3;
    const Eigen::Vector3d a = pbvs::rpy(e->camera_T_part.linear()) * vvs::kDegPerRad;
    std::fprintf(file_, ",%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%d,%.5f,%.5f", p.x(), p.y(), p.z(),
                 a.x(), a.y(), a.z(), e->tracked ? 1 : 0, e->iterations, e->position_std() * 1e3,
                 e->rotation_std() * vvs::kDegPerRad);
  }
  std::fprintf(file_, ",%.4f,%.4f,%.4f,%.4f,%.4f,%.4f", r.error[0] * 1e3, r.error[1] * 1e3,
               r.error[2] * 1e3, r.error[3] * vvs::kDegPerRad, r.error[4] * vvs::kDegPerRad,
               r.error[5] * vvs::kDegPerRad);
  std::fprintf(file_, ",%.5f,%.5f,%.5f,%.5f,%.5f,%.5f", r.dp.x() * 1e3, r.dp.y() * 1e3,
               r.dp.z() * 1e3, r.dw.x() * vvs::kDegPerRad, r.dw.y() * vvs::kDegPerRad,
               r.dw.z() * vvs::kDegPerRad);
  for (const auto& t : r.truth_error) {
    if (t)
      std::fprintf(file_, ",%.4f,%.4f", t->translation_m.norm() * 1e3,
                   t->rotation_rad.norm() * vvs::kDegPerRad);
    else
      std::fputs(",,", file_);
  }
  if (r.hand_disagreement_m)
    std::fprintf(file_, ",%.4f", *r.hand_disagreement_m * 1e3);
  else
    std::fputc(',', file_);
  std::fputc('\n', file_);
  std::fflush(file_);  // a line per frame: readers (tests, plots) follow it live
}

}  // namespace vvs::server
