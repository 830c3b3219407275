#pragma once
// How a renderer lights surfaces: intensity = albedo (ambient + diffuse
// max(n·l, 0)) + specular (n·h)^shininess (Blinn-Phong, white highlights), for
// one directional light `light_direction` (towards the light, in the camera's
// frame). A zero direction puts the light at the camera (a headlight: what the
// estimators assume by default, a part's appearance then depending on its
// angle to the viewer only). Two-sided; no shadows.

#include <cmath>
#include <stdexcept>

#include <Eigen/Core>

namespace vvs::render {

struct Shading {
  Eigen::Vector3d light_direction = Eigen::Vector3d::Zero();
  double ambient = 0.35, diffuse = 0.65, specular = 0, shininess = 32;
};

// Set-up check: throws std::invalid_argument for values out of range.
inline void check_shading(const Shading& s) {
  const auto within = [](double v, double lo, double hi) {
    return std::isfinite(v) && v >= lo && v <= hi;
  };
  if (!s.light_direction.allFinite() || !within(s.ambient, 0, 1) || !within(s.diffuse, 0, 2) ||
      !within(s.specular, 0, 1) || !within(s.shininess, 1, 1000))
    throw std::invalid_argument(
        "shading: ambient 0..1, diffuse 0..2, specular 0..1, shininess 1..1000 and a finite "
        "light direction");
}

}  // namespace vvs::render
