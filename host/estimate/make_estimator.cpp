#include <algorithm>
#include <cctype>
#include <utility>

#include "host/estimate/estimator_config.hpp"

namespace vvs::estimate {
namespace {

// Each setting keeps its default unless given. Ranges are what the estimators
// work with, not what they were tuned at.
template <class T>
void integer(ConfigSection& s, std::string_view key, T& out, std::int64_t lo, std::int64_t hi) {
  out = static_cast<T>(s.integer(key, lo, hi, out));
}
void number(ConfigSection& s, std::string_view key, double& out, double lo, double hi) {
  out = s.number(key, lo, hi, out);
}
void boolean(ConfigSection& s, std::string_view key, bool& out) {
  out = s.boolean(key, out);
}

void read_ours(ConfigSection& s, PhotometricOptions& o) {
  integer(s, "levels", o.levels, 1, 5);
  integer(s, "max_iterations", o.max_iterations, 1, 1000);
  integer(s, "max_points", o.max_points, 20, 1'000'000);
  integer(s, "cell_px", o.cell_px, 1, 64);
  integer(s, "template_supersample", o.template_supersample, 1, 4);
  number(s, "smoothing_sigma", o.smoothing_sigma, 0, 10);
  number(s, "final_translation_m", o.final_translation_m, 0, 1);
  number(s, "final_rotation_rad", o.final_rotation_rad, 0, 3.2);
  integer(s, "final_rerenders", o.final_rerenders, 0, 100);
  number(s, "min_gradient", o.min_gradient, 0, 1000);
  number(s, "refresh_translation_m", o.refresh_translation_m, 0, 1);
  number(s, "refresh_rotation_rad", o.refresh_rotation_rad, 0, 3.2);
  number(s, "tukey_c", o.tukey_c, 1, 1000);
  number(s, "min_sigma", o.min_sigma, 0.01, 255);
  boolean(s, "photometric", o.photometric);
  boolean(s, "predict", o.predict);
  number(s, "min_valid_fraction", o.min_valid_fraction, 0, 1);
  number(s, "min_inlier_fraction", o.min_inlier_fraction, 0, 1);
  number(s, "min_correlation", o.min_correlation, -1, 1);
  number(s, "coarse_below_correlation", o.coarse_below_correlation, -1, 1);
  number(s, "max_rotation_std_rad", o.max_rotation_std_rad, 0, 10);
  number(s, "max_position_std_m", o.max_position_std_m, 0, 10);
  number(s, "search_radius_m", o.search_radius_m, 0, 1);
  number(s, "search_step_m", o.search_step_m, 1e-4, 1);
  number(s, "search_rotation_rad", o.search_rotation_rad, 0, 3.2);
  integer(s, "search_rotation_steps", o.search_rotation_steps, 0, 10);
  boolean(s, "learn_appearance", o.learn_appearance);
  number(s, "region_angle_rad", o.region_angle_rad, 0, 3.2);
  number(s, "appearance_rate", o.appearance_rate, 0, 1);
  number(s, "stop_step_std", o.stop_step_std, 0, 100);
  if (s.has("light_direction")) {
    const auto d = s.numbers<3>("light_direction", -1e6, 1e6);
    o.shading.light_direction = Eigen::Vector3d(d[0], d[1], d[2]);
  }
  number(s, "ambient", o.shading.ambient, 0, 1);
  number(s, "diffuse", o.shading.diffuse, 0, 2);
  number(s, "specular", o.shading.specular, 0, 1);
  number(s, "shininess", o.shading.shininess, 1, 1000);
  boolean(s, "estimate_light", o.estimate_light);
  number(s, "light_rate", o.light_rate, 0, 1);
  number(s, "light_change_rad", o.light_change_rad, 0, 3.2);
  number(s, "light_min_spread", o.light_min_spread, 0, 1);
}

void read_paper(ConfigSection& s, PaperOptions& o) {
  integer(s, "max_iterations", o.max_iterations, 1, 10000);
  number(s, "h_t", o.h_t, 1e-7, 0.1);
  number(s, "h_r", o.h_r, 1e-6, 0.5);
  number(s, "eta_t", o.eta_t, 1e-20, 1);
  number(s, "eta_r", o.eta_r, 1e-20, 1);
  number(s, "min_step_t", o.min_step_t, 0, 1);
  number(s, "min_step_r", o.min_step_r, 0, 1);
  integer(s, "roi_margin_px", o.roi_margin_px, 0, 1000);
}

bool is_ours(std::string_view method) {
  return method == "ours" || method == "gn";
}

}  // namespace

EstimatorConfig read_estimator_config(ConfigSection& section) {
  EstimatorConfig c;
  c.method = section.choice(
      "method", {"ours", "gn", "paper-wls", "paper-hybrid", "paper-hybrid-lsq"}, "ours");
  if (!is_ours(c.method)) c.paper.mode = c.method.substr(std::string_view("paper-").size());
  if (auto s = section.optional_section("settings")) {
    if (is_ours(c.method))
      read_ours(*s, c.ours);
    else
      read_paper(*s, c.paper);
  }
  return c;
}

// The characters a method, a setting's name and its value may have on a
// command line: nothing that YAML reads as structure (no ':', '#', quotes,
// braces or line breaks), so the text is exactly one key and one value.
bool plain(std::string_view text, std::string_view allowed) {
  return !text.empty() && std::all_of(text.begin(), text.end(), [&](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) ||
           allowed.find(ch) != std::string_view::npos;
  });
}

EstimatorConfig estimator_config(std::string_view method,
                                 const std::vector<std::string>& key_values) {
  if (!plain(method, "-"))
    throw ConfigError("--set: method '" + std::string(method) + "': letters, digits and '-' only");
  std::string yaml = "method: " + std::string(method) + "\nsettings:\n";
  if (key_values.empty()) yaml += "  {}\n";
  for (const auto& kv : key_values) {
    const auto eq = kv.find('=');
    const std::string key = eq == std::string::npos ? kv : kv.substr(0, eq);
    std::string value = eq == std::string::npos ? "" : kv.substr(eq + 1);
    if (!plain(key, "_") || !plain(value, "_.+-,[] "))
      throw ConfigError("--set: '" + kv +
                        "' is not key=value with a number, true/false or x,y,z as the value");
    if (value.find(',') != std::string::npos && value.front() != '[') value = "[" + value + "]";
    yaml += "  " + key + ": " + value + "\n";
  }
  ConfigFile file = ConfigFile::parse(yaml, "--set");
  ConfigSection root = file.root();
  EstimatorConfig c = read_estimator_config(root);
  file.finish();
  return c;
}

std::unique_ptr<StereoEstimator> make_estimator(const EstimatorConfig& config,
                                                render::GlContext& context,
                                                const camera::StereoCalibration& rig,
                                                const std::vector<parts::Mesh>& parts) {
  if (is_ours(config.method))
    return std::make_unique<PhotometricTracker>(context, rig, parts, config.ours);
  return std::make_unique<PaperVvs>(context, rig, parts, config.paper);
}

}  // namespace vvs::estimate
