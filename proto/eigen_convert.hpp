#pragma once
// Conversions between the wire messages and Eigen. Header-only, no allocation.

#include <Eigen/Geometry>

#include "proto/vvs.pb.h"

namespace vvs::proto {

inline Eigen::Vector3d to_eigen(const vvs::v1::Vector3& v) {
  return {v.x(), v.y(), v.z()};
}

inline void to_proto(const Eigen::Vector3d& v, vvs::v1::Vector3& out) {
  out.set_x(v.x());
  out.set_y(v.y());
  out.set_z(v.z());
}

inline Eigen::Isometry3d to_eigen(const vvs::v1::Pose& p) {
  const auto& q = p.orientation();
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized().toRotationMatrix();
  t.translation() = to_eigen(p.position_m());
  return t;
}

inline void to_proto(const Eigen::Isometry3d& t, vvs::v1::Pose& out) {
  to_proto(Eigen::Vector3d(t.translation()), *out.mutable_position_m());
  const Eigen::Quaterniond q(t.rotation());
  auto& o = *out.mutable_orientation();
  o.set_w(q.w());
  o.set_x(q.x());
  o.set_y(q.y());
  o.set_z(q.z());
}

// Rotation vector (axis * angle) to a rotation; the zero vector gives identity.
inline Eigen::Matrix3d rotation_from_vector(const Eigen::Vector3d& rv) {
  const double angle = rv.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rv / angle).toRotationMatrix();
}

}  // namespace vvs::proto
