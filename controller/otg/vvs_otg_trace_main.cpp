// vvs-otg-trace: the commanded trajectory of the trajectory generator for a
// scripted packet sequence, as CSV (for operators, plots and cross-checks).
//   vvs-otg-trace --mode paper --cycle-ms 10 --dp-mm 10,0,0 --arrivals-ms 0,10,21,29
// Every packet asks for --dp-mm / --do-deg unless --packets-mm gives one
// displacement per arrival ("x,y,z;x,y,z;..."). Units: ms, mm, deg (SI inside).
#include <cstdio>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/units.hpp"
#include "controller/otg/otg.hpp"

namespace {

Eigen::Vector3d parse3(const std::string& text, const char* what) {
  std::stringstream in(text);
  Eigen::Vector3d v;
  char c1 = 0, c2 = 0;
  if (!(in >> v.x() >> c1 >> v.y() >> c2 >> v.z()) || c1 != ',' || c2 != ',' || !v.allFinite()) {
    throw std::invalid_argument(std::string(what) + ": expected x,y,z, got '" + text + "'");
  }
  return v;
}

std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, sep);) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vvs-otg-trace: the trajectory generator's output for a packet sequence, as CSV."};
  std::string mode = "paper", v0 = "0,0,0", w0 = "0,0,0", dp = "0,0,0", dor = "0,0,0";
  std::string arrivals = "0", packets, packet_rotations;
  double dt_ms = 1.0, cycle_ms = 10.0, duration_ms = -1;
  app.add_option("--mode", mode, "paper | project")->check(CLI::IsMember({"paper", "project"}));
  app.add_option("--dt-ms", dt_ms, "control period Δt")->check(CLI::Range(0.01, 100.0));
  app.add_option("--cycle-ms", cycle_ms, "image cycle T sent with each packet")
      ->check(CLI::Range(0.1, 10000.0));
  app.add_option("--v0-mm-s", v0, "start velocity x,y,z");
  app.add_option("--w0-deg-s", w0, "start angular velocity x,y,z");
  app.add_option("--dp-mm", dp, "displacement of every packet x,y,z");
  app.add_option("--do-deg", dor, "rotation vector of every packet x,y,z");
  app.add_option("--arrivals-ms", arrivals, "packet arrival times, comma-separated");
  app.add_option("--packets-mm", packets, "per-packet displacements 'x,y,z;x,y,z;...'");
  app.add_option("--packets-deg", packet_rotations, "per-packet rotation vectors 'x,y,z;...'");
  app.add_option("--duration-ms", duration_ms, "trace length (default: last arrival + 3 T)");
  // servo-controller's defaults (its otg: section)
  double v_max = 250, a_max = 5000, j_max = 50'000, w_max = 60, al_max = 450, jw_max = 11'000;
  app.add_option("--max-velocity-mm-s", v_max, "Cartesian limits, as otg: in the controller")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-acceleration-mm-s2", a_max)->check(CLI::PositiveNumber);
  app.add_option("--max-jerk-mm-s3", j_max)->check(CLI::PositiveNumber);
  app.add_option("--max-angular-velocity-deg-s", w_max)->check(CLI::PositiveNumber);
  app.add_option("--max-angular-acceleration-deg-s2", al_max)->check(CLI::PositiveNumber);
  app.add_option("--max-angular-jerk-deg-s3", jw_max)->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);

  try {
    std::vector<double> times;
    for (const auto& t : split(arrivals, ',')) times.push_back(std::stod(t) * 1e-3);
    if (times.empty()) throw std::invalid_argument("--arrivals-ms needs at least one time");
    for (std::size_t i = 1; i < times.size(); ++i) {
      if (times[i] < times[i - 1]) throw std::invalid_argument("--arrivals-ms must not decrease");
    }
    const auto per_dp = split(packets, ';'), per_do = split(packet_rotations, ';');
    if (!per_dp.empty() && per_dp.size() != times.size()) {
      throw std::invalid_argument("--packets-mm needs one displacement per arrival");
    }
    if (!per_do.empty() && per_do.size() != times.size()) {
      throw std::invalid_argument("--packets-deg needs one rotation per arrival");
    }
    vvs::otg::OtgConfig cfg;
    cfg.mode = mode == "paper" ? vvs::otg::OtgMode::paper : vvs::otg::OtgMode::project;
    cfg.period_s = dt_ms * 1e-3;
    cfg.limits = {v_max * 1e-3,
                  a_max * 1e-3,
                  j_max * 1e-3,
                  w_max * vvs::kRadPerDeg,
                  al_max * vvs::kRadPerDeg,
                  jw_max * vvs::kRadPerDeg};
    vvs::otg::Otg otg(cfg);
    otg.reset(Eigen::Isometry3d::Identity(), parse3(v0, "--v0-mm-s") * 1e-3,
              parse3(w0, "--w0-deg-s") * vvs::kRadPerDeg);
    const double end_s = duration_ms >= 0 ? duration_ms * 1e-3 : times.back() + 3 * cycle_ms * 1e-3;
    std::printf(
        "t_ms,x_mm,y_mm,z_mm,rx_deg,ry_deg,rz_deg,vx_mm_s,vy_mm_s,vz_mm_s,wx_deg_s,wy_deg_s,wz_deg_"
        "s\n");
    std::size_t next = 0;
    const auto ticks = static_cast<long>(end_s / cfg.period_s + 0.5);
    for (long k = 0; k <= ticks; ++k) {
      const double t = static_cast<double>(k) * cfg.period_s;
      // A packet is taken by the first tick that starts at or after its arrival:
      // the step from t - Δt to t is the first of its segment.
      while (k > 0 && next < times.size() && times[next] <= t - cfg.period_s + 1e-12) {
        vvs::otg::OtgPacket p;
        p.delta_position_m =
            (per_dp.empty() ? parse3(dp, "--dp-mm") : parse3(per_dp[next], "--packets-mm")) * 1e-3;
        p.delta_rotation_rad =
            (per_do.empty() ? parse3(dor, "--do-deg") : parse3(per_do[next], "--packets-deg")) *
            vvs::kRadPerDeg;
        p.image_cycle_s = cycle_ms * 1e-3;
        otg.command(p, t - cfg.period_s);
        ++next;
      }
      const auto& s = k == 0 ? otg.state() : otg.step();
      const Eigen::AngleAxisd aa(s.rotation);
      const Eigen::Vector3d rv = aa.axis() * aa.angle() / vvs::kRadPerDeg;
      const Eigen::Vector3d p = s.position_m * 1e3, v = s.velocity_m_s * 1e3,
                            w = s.angular_velocity_rad_s / vvs::kRadPerDeg;
      std::printf("%.3f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n", t * 1e3,
                  p.x(), p.y(), p.z(), rv.x(), rv.y(), rv.z(), v.x(), v.y(), v.z(), w.x(), w.y(),
                  w.z());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vvs-otg-trace: %s\n", e.what());
    return 2;
  }
  return 0;
}
