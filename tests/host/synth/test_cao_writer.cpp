// ViSP .cao models from part meshes (host/synth/cao_writer): coplanar
// triangles become one polygon face, holes become faces of their own, the
// faces face outwards, and the file reads back the way ViSP's reader walks it.
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "host/parts/part_model.hpp"
#include "host/synth/cao_writer.hpp"
#include "support/temp_dir.hpp"

namespace vvs::synth {
namespace {

const std::filesystem::path kParts = VVS_SOURCE_DIR "/hw/models/parts";

// A box as renderers want it: four corners of its own per side (own normals),
// two triangles per side, counter-clockwise seen from outside.
parts::Mesh box_mesh(Eigen::Vector3f lo, Eigen::Vector3f hi) {
  parts::Mesh m;
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      Eigen::Vector3f n = Eigen::Vector3f::Zero();
      n[axis] = side ? 1.0f : -1.0f;
      const auto base = static_cast<std::uint32_t>(m.positions.size());
      for (auto [a, b] : {std::pair{0, 0}, std::pair{1, 0}, std::pair{1, 1}, std::pair{0, 1}}) {
        Eigen::Vector3f p;
        p[axis] = side ? hi[axis] : lo[axis];
        p[u] = a ? hi[u] : lo[u];
        p[v] = b ? hi[v] : lo[v];
        m.positions.push_back(p);
        m.normals.push_back(n);
      }
      // (u, v) is counter-clockwise about +axis; the -axis side winds the other way.
      if (side)
        for (std::uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) m.indices.push_back(base + i);
      else
        for (std::uint32_t i : {0u, 2u, 1u, 0u, 3u, 2u}) m.indices.push_back(base + i);
    }
  }
  return m;
}

// Newell's normal of a face, as ViSP's visibility test computes it.
Eigen::Vector3d newell(const CaoModel& m, const CaoFace& f) {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < f.points.size(); ++i)
    n += m.points[static_cast<std::size_t>(f.points[i])].cross(
        m.points[static_cast<std::size_t>(f.points[(i + 1) % f.points.size()])]);
  return n;
}

Eigen::Vector3d centroid(const CaoModel& m, const CaoFace& f) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int i : f.points) c += m.points[static_cast<std::size_t>(i)];
  return c / static_cast<double>(f.points.size());
}

// The file as ViSP's loadCAOModel walks it: "V1", then counted sections of
// points, lines, faces from lines, faces from points (count, indices, then
// optional key=value parameters), cylinders, circles; '#' lines are comments.
struct ParsedCao {
  std::vector<Eigen::Vector3d> points;
  std::vector<std::vector<int>> faces;
  std::vector<std::string> face_params;
  int lines = -1, line_faces = -1, cylinders = -1, circles = -1;
};

ParsedCao parse_cao(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::vector<std::string> rows;
  std::string row;
  while (std::getline(in, row)) {
    EXPECT_FALSE(row.empty()) << "ViSP's reader does not skip blank lines";
    if (!row.empty() && row[0] != '#') rows.push_back(row);
  }
  ParsedCao out;
  std::size_t r = 0;
  const auto next = [&]() -> std::istringstream {
    if (r >= rows.size()) {
      ADD_FAILURE() << "the file ends early";
      return std::istringstream("");
    }
    return std::istringstream(rows[r++]);
  };
  const auto count = [&]() {
    int n = -1;
    next() >> n;
    return n;
  };
  EXPECT_EQ(next().str(), "V1");
  const int points = count();
  for (int k = 0; k < points; ++k) {
    Eigen::Vector3d p(NAN, NAN, NAN);
    next() >> p.x() >> p.y() >> p.z();
    out.points.push_back(p);
  }
  out.lines = count();
  out.line_faces = count();
  const int faces = count();
  for (int k = 0; k < faces; ++k) {
    auto s = next();
    int n = 0;
    s >> n;
    std::vector<int> f(static_cast<std::size_t>(n), -1);
    for (int& i : f) s >> i;
    out.faces.push_back(f);
    std::string rest;
    std::getline(s, rest);
    out.face_params.push_back(rest);
  }
  out.cylinders = count();
  out.circles = count();
  EXPECT_EQ(r, rows.size()) << "rows after the circles";
  return out;
}

TEST(CaoWriter, ABoxIsSixQuadsOnEightPointsFacingOutwards) {
  const auto mesh = box_mesh({-0.01f, -0.006f, -0.03f}, {0.01f, 0.006f, -0.008f});
  ASSERT_EQ(mesh.positions.size(), 24u);
  ASSERT_EQ(mesh.triangles(), 12u);
  const CaoModel m = cao_model(mesh);
  EXPECT_EQ(m.points.size(), 8u);
  ASSERT_EQ(m.faces.size(), 6u);
  const Eigen::Vector3d centre(0, 0, -0.019);
  for (const auto& f : m.faces) {
    EXPECT_EQ(f.points.size(), 4u) << f.name;
    EXPECT_EQ(f.name.rfind("face", 0), 0u) << f.name;
    // Outwards: the Newell normal points away from the box's centre.
    EXPECT_GT(newell(m, f).dot(centroid(m, f) - centre), 0) << f.name;
  }
}

TEST(CaoWriter, TheMeshNormalsDecideTheWinding) {
  // The same box with every triangle wound the wrong way: the normals decide.
  auto mesh = box_mesh({0, 0, 0}, {0.02f, 0.02f, 0.02f});
  for (std::size_t t = 0; t < mesh.indices.size(); t += 3)
    std::swap(mesh.indices[t + 1], mesh.indices[t + 2]);
  const CaoModel m = cao_model(mesh);
  ASSERT_EQ(m.faces.size(), 6u);
  for (const auto& f : m.faces)
    EXPECT_GT(newell(m, f).dot(centroid(m, f) - Eigen::Vector3d(0.01, 0.01, 0.01)), 0) << f.name;
}

TEST(CaoWriter, TheWrittenFileParsesBack) {
  const auto mesh = box_mesh({-0.02f, -0.015f, -0.02f}, {0.02f, 0.015f, 0.0f});
  const CaoModel m = cao_model(mesh);
  test::TempDir dir;
  const auto file = dir.path() / "box.cao";
  write_cao(mesh, file, "box");
  const ParsedCao p = parse_cao(file);
  ASSERT_EQ(p.points.size(), 8u);
  for (std::size_t i = 0; i < p.points.size(); ++i)
    EXPECT_LT((p.points[i] - m.points[i]).norm(), 1e-8) << i;
  EXPECT_EQ(p.lines, 0);
  EXPECT_EQ(p.line_faces, 0);
  ASSERT_EQ(p.faces.size(), 6u);
  for (std::size_t k = 0; k < p.faces.size(); ++k) {
    EXPECT_EQ(p.faces[k], m.faces[k].points);
    for (int i : p.faces[k]) {
      EXPECT_GE(i, 0);
      EXPECT_LT(i, 8);
    }
    EXPECT_EQ(p.face_params[k], " name=" + m.faces[k].name);
  }
  EXPECT_EQ(p.cylinders, 0);
  EXPECT_EQ(p.circles, 0);
}

TEST(CaoWriter, TheJacksTopIsOneFaceWithItsSocketMouthAsAHoleFace) {
  // Box without its top (5), the top's four quads merged into one rectangle
  // plus the socket mouth (2), four socket walls and the floor (5).
  const CaoModel m = cao_model(parts::load_part(kParts / "jack.yaml").mesh);
  EXPECT_EQ(m.points.size(), 16u);
  ASSERT_EQ(m.faces.size(), 12u);
  int holes = 0;
  for (const auto& f : m.faces) {
    EXPECT_EQ(f.points.size(), 4u) << f.name;
    if (f.name.rfind("hole", 0) != 0) continue;
    ++holes;
    // The mouth faces +z like the top face it lies in, and is 8.4 x 5.4 mm.
    const Eigen::Vector3d n = newell(m, f);
    EXPECT_NEAR(n.normalized().z(), 1.0, 1e-9);
    EXPECT_NEAR(0.5 * n.norm(), 8.4e-3 * 5.4e-3, 1e-9);
    EXPECT_NEAR(centroid(m, f).z(), 0.0, 1e-9);
  }
  EXPECT_EQ(holes, 1);
}

TEST(CaoWriter, TheCdIsTwoOutlinesTwoHolesAndItsFacets) {
  // Label side and underside: one 96-gon each with a 96-gon hole; rim and
  // hole wall: 96 quads each (not coplanar with their neighbours).
  const CaoModel m = cao_model(parts::load_part(kParts / "cd.yaml").mesh);
  EXPECT_EQ(m.points.size(), 4u * 96);
  ASSERT_EQ(m.faces.size(), 4u + 2 * 96);
  int polygons = 0, holes = 0, quads = 0;
  for (const auto& f : m.faces) {
    if (f.points.size() == 96) {
      ++polygons;
      if (f.name.rfind("hole", 0) == 0) ++holes;
    } else if (f.points.size() == 4) {
      ++quads;
    }
  }
  EXPECT_EQ(polygons, 4);
  EXPECT_EQ(holes, 2);
  EXPECT_EQ(quads, 2 * 96);
}

TEST(CaoWriter, ADegenerateOrEmptyMeshGivesNoFaces) {
  parts::Mesh m;
  EXPECT_TRUE(cao_model(m).faces.empty());
  m.positions = {{0, 0, 0}, {1e-3f, 0, 0}, {2e-3f, 0, 0}};
  m.indices = {0, 1, 2};
  const CaoModel c = cao_model(m);
  EXPECT_TRUE(c.faces.empty());
  EXPECT_TRUE(c.points.empty());
}

}  // namespace
}  // namespace vvs::synth
