#pragma once
// Which estimator, and its settings, typed: the option structs' fields by name
// (photometric_tracker.hpp, paper_vvs.hpp), each read with its range by the
// strict reader (common/config_reader.hpp), unknown names refused. A
// configuration's section:
//
//   estimator:
//     method: ours   # ours (alias gn), paper-wls, paper-hybrid, paper-hybrid-lsq
//     settings: {levels: 2, estimate_light: false, light_direction: [0, 0, -1]}
//
// Command lines give the same settings as key=value (levels=2,
// light_direction=0,0,-1), read by the same reader.
// Set-up only; throws vvs::ConfigError naming the file (or "--set") and key.

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/config_reader.hpp"
#include "host/estimate/paper_vvs.hpp"
#include "host/estimate/photometric_tracker.hpp"

namespace vvs::estimate {

struct EstimatorConfig {
  std::string method = "ours";
  PhotometricOptions ours;  // method ours
  PaperOptions paper;       // the paper's methods; its mode follows from the method
};

// `method` and `settings` (both optional) of a configuration's estimator section.
EstimatorConfig read_estimator_config(ConfigSection& section);

// The method and settings "key=value" as a command line gives them: each value
// is read as YAML (a list as [x, y, z], or as x,y,z), through read_estimator_config.
EstimatorConfig estimator_config(std::string_view method,
                                 const std::vector<std::string>& key_values = {});

// Thread rule: the context's owner (the estimator renders on it).
std::unique_ptr<StereoEstimator> make_estimator(const EstimatorConfig& config,
                                                render::GlContext& context,
                                                const camera::StereoCalibration& rig,
                                                const std::vector<parts::Mesh>& parts);

}  // namespace vvs::estimate
