#include "host/synth/cao_writer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <unordered_map>
#include <utility>

#include "common/atomic_file.hpp"

namespace vvs::synth {
namespace {

// Geometric tolerances, absolute: the parts are millimetre to decimetre sized
// and stored as float metres (a few nm of rounding), so 1 µm separates
// "the same" from "different" with margin on both sides.
constexpr double kTolerance = 1e-6;       // m: same point, point on a segment or a plane
constexpr double kSameNormal = 1 - 1e-6;  // cos of about 0.08 deg: the same plane orientation
constexpr double kMinArea = 1e-14;        // m² (twice the area): a degenerate triangle

// Merges vertices closer than kTolerance (the mesh repeats each corner once
// per face so that faces can have their own normals and texture coordinates).
class Welder {
 public:
  int add(const Eigen::Vector3d& p) {
    const Cell c = cell(p);
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          const auto it = grid_.find(key({c[0] + dx, c[1] + dy, c[2] + dz}));
          if (it == grid_.end()) continue;
          for (int i : it->second)
            if ((points_[static_cast<std::size_t>(i)] - p).norm() <= kTolerance) return i;
        }
    const int i = static_cast<int>(points_.size());
    points_.push_back(p);
    grid_[key(c)].push_back(i);
    return i;
  }
  const std::vector<Eigen::Vector3d>& points() const { return points_; }

 private:
  using Cell = std::array<std::int64_t, 3>;
  static Cell cell(const Eigen::Vector3d& p) {
    return {static_cast<std::int64_t>(std::floor(p.x() / kTolerance)),
            static_cast<std::int64_t>(std::floor(p.y() / kTolerance)),
            static_cast<std::int64_t>(std::floor(p.z() / kTolerance))};
  }
  static std::uint64_t key(const Cell& c) {
    // Mixing the three cell coordinates; collisions only cost a longer scan.
    std::uint64_t h = 1469598103934665603ull;
    for (std::int64_t v : c) h = (h ^ static_cast<std::uint64_t>(v)) * 1099511628211ull;
    return h;
  }
  std::vector<Eigen::Vector3d> points_;
  std::unordered_map<std::uint64_t, std::vector<int>> grid_;
};

struct Triangle {
  std::array<int, 3> v;
  Eigen::Vector3d normal;  // unit, the side the triangle faces
};

struct Plane {
  Eigen::Vector3d normal;
  double offset = 0;  // normal · p for the plane's points
  std::vector<int> triangles;
};

// Directed boundary edges of one plane's triangles: an edge and its reverse
// cancel (shared by two neighbouring triangles); what is left is the outline,
// with the polygon on its left seen from the normal's side.
class Boundary {
 public:
  void add(int a, int b) {
    const auto reverse = count_.find({b, a});
    if (reverse != count_.end()) {
      if (--reverse->second == 0) count_.erase(reverse);
    } else {
      ++count_[{a, b}];
    }
  }
  // Takes the edges out as a map from start point to the end points.
  std::multimap<int, int> take() {
    std::multimap<int, int> out;
    for (const auto& [edge, n] : count_)
      for (int k = 0; k < n; ++k) out.emplace(edge.first, edge.second);
    count_.clear();
    return out;
  }

 private:
  std::map<std::pair<int, int>, int> count_;
};

double signed_area(const std::vector<Eigen::Vector3d>& p, const std::vector<int>& loop,
                   const Eigen::Vector3d& normal) {
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < loop.size(); ++i)
    s += p[static_cast<std::size_t>(loop[i])].cross(
        p[static_cast<std::size_t>(loop[(i + 1) % loop.size()])]);
  return 0.5 * normal.dot(s);
}

// Drops vertices that lie on the straight line through their neighbours (a
// T-junction or a triangle corner in the middle of a polygon's side).
void drop_collinear(const std::vector<Eigen::Vector3d>& p, std::vector<int>& loop) {
  bool changed = true;
  while (changed && loop.size() > 3) {
    changed = false;
    for (std::size_t i = 0; i < loop.size() && loop.size() > 3; ++i) {
      const auto& a = p[static_cast<std::size_t>(loop[(i + loop.size() - 1) % loop.size()])];
      const auto& b = p[static_cast<std::size_t>(loop[i])];
      const auto& c = p[static_cast<std::size_t>(loop[(i + 1) % loop.size()])];
      const Eigen::Vector3d ac = c - a;
      const double len = ac.norm();
      if (len <= kTolerance) continue;
      const double t = (b - a).dot(ac) / (len * len);
      if (t > 0 && t < 1 && (a + t * ac - b).norm() <= kTolerance) {
        loop.erase(loop.begin() + static_cast<std::ptrdiff_t>(i));
        changed = true;
      }
    }
  }
}

// Follows the directed edges into closed loops. Where two loops touch in one
// point (two outgoing edges), the leftmost turn is taken, which keeps each
// loop simple. Chains that do not close (a broken mesh) are dropped.
std::vector<std::vector<int>> loops(const std::vector<Eigen::Vector3d>& p,
                                    std::multimap<int, int> edges, const Eigen::Vector3d& normal) {
  std::vector<std::vector<int>> out;
  while (!edges.empty()) {
    const int start = edges.begin()->first;
    int prev = start, cur = edges.begin()->second;
    edges.erase(edges.begin());
    std::vector<int> loop{start};
    bool closed = true;
    while (cur != start) {
      loop.push_back(cur);
      const auto [lo, hi] = edges.equal_range(cur);
      if (lo == hi) {
        closed = false;
        break;
      }
      const Eigen::Vector3d in =
          p[static_cast<std::size_t>(cur)] - p[static_cast<std::size_t>(prev)];
      auto best = lo;
      double best_turn = -10;
      for (auto it = lo; it != hi; ++it) {
        const Eigen::Vector3d o =
            p[static_cast<std::size_t>(it->second)] - p[static_cast<std::size_t>(cur)];
        const double turn = std::atan2(normal.dot(in.cross(o)), in.dot(o));
        if (turn > best_turn) {
          best_turn = turn;
          best = it;
        }
      }
      prev = cur;
      cur = best->second;
      edges.erase(best);
      if (loop.size() > p.size() + 1) {  // cannot happen for closed outlines
        closed = false;
        break;
      }
    }
    if (closed && loop.size() >= 3) out.push_back(std::move(loop));
  }
  return out;
}

}  // namespace

CaoModel cao_model(const parts::Mesh& mesh) {
  Welder welder;
  std::vector<int> weld(mesh.positions.size());
  for (std::size_t i = 0; i < mesh.positions.size(); ++i)
    weld[i] = welder.add(mesh.positions[i].cast<double>());
  const auto& p = welder.points();
  const auto at = [&](int i) -> const Eigen::Vector3d& { return p[static_cast<std::size_t>(i)]; };

  std::vector<Triangle> triangles;
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    const std::array<std::uint32_t, 3> src{mesh.indices[t], mesh.indices[t + 1],
                                           mesh.indices[t + 2]};
    if (std::any_of(src.begin(), src.end(), [&](auto i) { return i >= mesh.positions.size(); }))
      continue;
    Triangle tri{{weld[src[0]], weld[src[1]], weld[src[2]]}, {}};
    Eigen::Vector3d n = (at(tri.v[1]) - at(tri.v[0])).cross(at(tri.v[2]) - at(tri.v[0]));
    if (n.norm() < kMinArea) continue;
    if (mesh.normals.size() == mesh.positions.size()) {
      const Eigen::Vector3f s = mesh.normals[src[0]] + mesh.normals[src[1]] + mesh.normals[src[2]];
      if (n.dot(s.cast<double>()) < 0) {
        std::swap(tri.v[1], tri.v[2]);
        n = -n;
      }
    }
    tri.normal = n.normalized();
    triangles.push_back(tri);
  }

  std::vector<Plane> planes;
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    const Triangle& tri = triangles[t];
    const double offset = tri.normal.dot(at(tri.v[0]));
    auto it = std::find_if(planes.begin(), planes.end(), [&](const Plane& pl) {
      return pl.normal.dot(tri.normal) > kSameNormal && std::abs(pl.offset - offset) <= kTolerance;
    });
    if (it == planes.end()) {
      planes.push_back({tri.normal, offset, {}});
      it = planes.end() - 1;
    }
    it->triangles.push_back(static_cast<int>(t));
  }

  CaoModel model;
  std::vector<int> renumber(p.size(), -1);
  int holes = 0, faces = 0;
  for (const Plane& plane : planes) {
    std::vector<int> verts;
    for (int t : plane.triangles)
      for (int v : triangles[static_cast<std::size_t>(t)].v) verts.push_back(v);
    std::sort(verts.begin(), verts.end());
    verts.erase(std::unique(verts.begin(), verts.end()), verts.end());
    Boundary boundary;
    for (int t : plane.triangles) {
      const auto& v = triangles[static_cast<std::size_t>(t)].v;
      for (int e = 0; e < 3; ++e) {
        const int a = v[static_cast<std::size_t>(e)], b = v[static_cast<std::size_t>((e + 1) % 3)];
        // Split the edge where a corner of a neighbouring triangle lies on it
        // (a T-junction), so that the pieces cancel against the neighbours' edges.
        const Eigen::Vector3d ab = at(b) - at(a);
        const double len2 = ab.squaredNorm();
        std::vector<std::pair<double, int>> on;
        for (int c : verts) {
          if (c == a || c == b) continue;
          const double s = (at(c) - at(a)).dot(ab) / len2;
          if (s > 0 && s < 1 && (at(a) + s * ab - at(c)).norm() <= kTolerance)
            on.emplace_back(s, c);
        }
        std::sort(on.begin(), on.end());
        int from = a;
        for (const auto& [s, c] : on) {
          boundary.add(from, c);
          from = c;
        }
        boundary.add(from, b);
      }
    }
    for (auto& loop : loops(p, boundary.take(), plane.normal)) {
      drop_collinear(p, loop);
      const double area = signed_area(p, loop, plane.normal);
      if (std::abs(area) < kMinArea) continue;
      CaoFace face;
      if (area < 0) {  // a hole: clockwise; written as its own face facing the same way
        std::reverse(loop.begin(), loop.end());
        face.name = "hole" + std::to_string(holes++);
      } else {
        face.name = "face" + std::to_string(faces++);
      }
      for (int v : loop) {
        auto& r = renumber[static_cast<std::size_t>(v)];
        if (r < 0) {
          r = static_cast<int>(model.points.size());
          model.points.push_back(at(v));
        }
        face.points.push_back(r);
      }
      model.faces.push_back(std::move(face));
    }
  }
  return model;
}

std::string cao_text(const CaoModel& model, const std::string& title) {
  // ViSP's reader: comment lines start with '#' in the first column, no blank
  // lines; each count is the first number on its line.
  std::string s = "V1\n# " + title +
                  " (host/synth/cao_writer.cpp): metres, part frame; faces counter-clockwise "
                  "seen from outside, holes are faces named hole*\n";
  char line[128];
  s += "# 3D points\n" + std::to_string(model.points.size()) + "\n";
  // Rounded to 10 nm (float metres carry a few nm of rounding): the
  // points print as the millimetre values of the files (0.0042, not 0.00419999985).
  const auto nm = [](double v) { return std::round(v * 1e8) / 1e8; };
  for (const auto& q : model.points) {
    std::snprintf(line, sizeof line, "%.9g %.9g %.9g\n", nm(q.x()), nm(q.y()), nm(q.z()));
    s += line;
  }
  s += "# 3D lines\n0\n# Faces from 3D lines\n0\n# Faces from 3D points\n" +
       std::to_string(model.faces.size()) + "\n";
  for (const auto& f : model.faces) {
    s += std::to_string(f.points.size());
    for (int i : f.points) s += " " + std::to_string(i);
    s += " name=" + f.name + "\n";
  }
  s += "# 3D cylinders\n0\n# 3D circles\n0\n";
  return s;
}

void write_cao(const parts::Mesh& mesh, const std::filesystem::path& file,
               const std::string& title) {
  write_file_atomically(file, cao_text(cao_model(mesh), title));
}

}  // namespace vvs::synth
