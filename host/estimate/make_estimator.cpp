#include <cstdlib>
#include <stdexcept>
#include <string>
#include <utility>

#include "host/estimate/paper_vvs.hpp"
#include "host/estimate/photometric_tracker.hpp"

namespace vvs::estimate {
namespace {

double number(const std::string& key, const std::string& v, double lo, double hi) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !(x >= lo && x <= hi))
    throw std::invalid_argument("setting " + key + "=" + v + ": expected a number in [" +
                                std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return x;
}

// Three numbers separated by commas: "x,y,z".
Eigen::Vector3d vector3(const std::string& key, const std::string& v) {
  Eigen::Vector3d out;
  std::size_t at = 0;
  for (int c = 0; c < 3; ++c) {
    const std::size_t comma = c < 2 ? v.find(',', at) : v.size();
    if (comma == std::string::npos)
      throw std::invalid_argument("setting " + key + "=" + v + ": expected x,y,z");
    out[c] = number(key, v.substr(at, comma - at), -1e6, 1e6);
    at = comma + 1;
  }
  return out;
}

bool boolean(const std::string& key, const std::string& v) {
  if (v == "true" || v == "1") return true;
  if (v == "false" || v == "0") return false;
  throw std::invalid_argument("setting " + key + "=" + v + ": expected true or false");
}

PhotometricOptions photometric_options(const Settings& settings) {
  PhotometricOptions o;
  for (const auto& [k, v] : settings) {
    if (k == "levels")
      o.levels = static_cast<int>(number(k, v, 1, 5));
    else if (k == "max_iterations")
      o.max_iterations = static_cast<int>(number(k, v, 1, 1000));
    else if (k == "max_points")
      o.max_points = static_cast<int>(number(k, v, 20, 1e6));
    else if (k == "cell_px")
      o.cell_px = static_cast<int>(number(k, v, 1, 64));
    else if (k == "template_supersample")
      o.template_supersample = static_cast<int>(number(k, v, 1, 4));
    else if (k == "smoothing_sigma")
      o.smoothing_sigma = number(k, v, 0, 10);
    else if (k == "final_translation_m")
      o.final_translation_m = number(k, v, 0, 1);
    else if (k == "final_rotation_rad")
      o.final_rotation_rad = number(k, v, 0, 3.2);
    else if (k == "final_rerenders")
      o.final_rerenders = static_cast<int>(number(k, v, 0, 100));
    else if (k == "min_gradient")
      o.min_gradient = number(k, v, 0, 1000);
    else if (k == "refresh_translation_m")
      o.refresh_translation_m = number(k, v, 0, 1);
    else if (k == "refresh_rotation_rad")
      o.refresh_rotation_rad = number(k, v, 0, 3.2);
    else if (k == "tukey_c")
      o.tukey_c = number(k, v, 1, 1000);
    else if (k == "min_sigma")
      o.min_sigma = number(k, v, 0.01, 255);
    else if (k == "photometric")
      o.photometric = boolean(k, v);
    else if (k == "predict")
      o.predict = boolean(k, v);
    else if (k == "min_valid_fraction")
      o.min_valid_fraction = number(k, v, 0, 1);
    else if (k == "min_inlier_fraction")
      o.min_inlier_fraction = number(k, v, 0, 1);
    else if (k == "min_correlation")
      o.min_correlation = number(k, v, -1, 1);
    else if (k == "coarse_below_correlation")
      o.coarse_below_correlation = number(k, v, -1, 1);
    else if (k == "max_rotation_std_rad")
      o.max_rotation_std_rad = number(k, v, 0, 10);
    else if (k == "max_position_std_m")
      o.max_position_std_m = number(k, v, 0, 10);
    else if (k == "search_radius_m")
      o.search_radius_m = number(k, v, 0, 1);
    else if (k == "search_step_m")
      o.search_step_m = number(k, v, 1e-4, 1);
    else if (k == "search_rotation_rad")
      o.search_rotation_rad = number(k, v, 0, 3.2);
    else if (k == "search_rotation_steps")
      o.search_rotation_steps = static_cast<int>(number(k, v, 0, 10));
    else if (k == "learn_appearance")
      o.learn_appearance = boolean(k, v);
    else if (k == "region_angle_rad")
      o.region_angle_rad = number(k, v, 0, 3.2);
    else if (k == "appearance_rate")
      o.appearance_rate = number(k, v, 0, 1);
    else if (k == "stop_step_std")
      o.stop_step_std = number(k, v, 0, 100);
    else if (k == "light_direction")
      o.shading.light_direction = vector3(k, v);
    else if (k == "ambient")
      o.shading.ambient = number(k, v, 0, 1);
    else if (k == "diffuse")
      o.shading.diffuse = number(k, v, 0, 2);
    else if (k == "specular")
      o.shading.specular = number(k, v, 0, 1);
    else if (k == "shininess")
      o.shading.shininess = number(k, v, 1, 1000);
    else if (k == "estimate_light")
      o.estimate_light = boolean(k, v);
    else if (k == "light_rate")
      o.light_rate = number(k, v, 0, 1);
    else if (k == "light_change_rad")
      o.light_change_rad = number(k, v, 0, 3.2);
    else if (k == "light_min_spread")
      o.light_min_spread = number(k, v, 0, 1);
    else
      throw std::invalid_argument("unknown setting '" + k + "' for method ours");
  }
  return o;
}

PaperOptions paper_options(std::string mode, const Settings& settings) {
  PaperOptions o;
  o.mode = std::move(mode);
  for (const auto& [k, v] : settings) {
    if (k == "max_iterations")
      o.max_iterations = static_cast<int>(number(k, v, 1, 10000));
    else if (k == "h_t")
      o.h_t = number(k, v, 1e-7, 0.1);
    else if (k == "h_r")
      o.h_r = number(k, v, 1e-6, 0.5);
    else if (k == "eta_t")
      o.eta_t = number(k, v, 1e-20, 1);
    else if (k == "eta_r")
      o.eta_r = number(k, v, 1e-20, 1);
    else if (k == "min_step_t")
      o.min_step_t = number(k, v, 0, 1);
    else if (k == "min_step_r")
      o.min_step_r = number(k, v, 0, 1);
    else if (k == "roi_margin_px")
      o.roi_margin_px = static_cast<int>(number(k, v, 0, 1000));
    else
      throw std::invalid_argument("unknown setting '" + k + "' for the paper's methods");
  }
  return o;
}

}  // namespace

std::pair<std::string, std::string> parse_setting(std::string_view text) {
  const auto eq = text.find('=');
  if (eq == std::string_view::npos || eq == 0)
    throw std::invalid_argument("setting '" + std::string(text) + "': expected key=value");
  return {std::string(text.substr(0, eq)), std::string(text.substr(eq + 1))};
}

void check_settings(std::string_view method, const Settings& settings) {
  if (method == "ours" || method == "gn") {
    photometric_options(settings);
  } else if (method == "paper-wls" || method == "paper-hybrid" || method == "paper-hybrid-lsq") {
    paper_options(std::string(method.substr(6)), settings);
  } else {
    throw std::invalid_argument("unknown method '" + std::string(method) +
                                "' (ours, paper-wls, paper-hybrid, paper-hybrid-lsq)");
  }
}

std::unique_ptr<StereoEstimator> make_estimator(std::string_view method, render::GlContext& context,
                                                const camera::StereoCalibration& rig,
                                                const std::vector<parts::Mesh>& parts,
                                                const Settings& settings) {
  check_settings(method, settings);
  if (method == "ours" || method == "gn")
    return std::make_unique<PhotometricTracker>(context, rig, parts, photometric_options(settings));
  return std::make_unique<PaperVvs>(context, rig, parts,
                                    paper_options(std::string(method.substr(6)), settings));
}

}  // namespace vvs::estimate
