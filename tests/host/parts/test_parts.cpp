// Part models: the shipped plug, jack and CD (made by hw/models/parts/make_parts.py),
// STL and PLY meshes with vertex colours, and clear errors for broken input.
#include <cstdlib>
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>

#include "host/parts/part_model.hpp"
#include "support/temp_dir.hpp"

namespace vvs::parts {
namespace {

const std::filesystem::path kParts = VVS_SOURCE_DIR "/hw/models/parts";

void expect_box(const Mesh& m, Eigen::Vector3f lo_mm, Eigen::Vector3f hi_mm) {
  EXPECT_LT((m.bounds.min() - lo_mm * 1e-3f).cwiseAbs().maxCoeff(), 1e-6f) << m.bounds.min();
  EXPECT_LT((m.bounds.max() - hi_mm * 1e-3f).cwiseAbs().maxCoeff(), 1e-6f) << m.bounds.max();
}

void expect_well_formed(const Mesh& m) {
  ASSERT_GT(m.triangles(), 0u);
  EXPECT_EQ(m.normals.size(), m.positions.size());
  EXPECT_EQ(m.uvs.size(), m.positions.size());
  for (auto i : m.indices) ASSERT_LT(i, m.positions.size());
  for (const auto& n : m.normals) ASSERT_NEAR(n.norm(), 1.0f, 1e-5f);
  for (const auto& uv : m.uvs) {
    ASSERT_GE(uv.minCoeff(), 0.0f);
    ASSERT_LE(uv.maxCoeff(), 1.0f);
  }
  ASSERT_EQ(m.texture.type(), CV_8UC3);
  EXPECT_EQ(m.texture.cols, 256);
  EXPECT_EQ(m.texture.rows, 256);
}

TEST(Parts, ThePlugJackAndCdLoadInMetresWithTheirTextures) {
  const auto plug = load_part(kParts / "plug.yaml");
  EXPECT_EQ(plug.name, "plug");
  expect_well_formed(plug.mesh);
  expect_box(plug.mesh, {-10, -6, 0}, {10, 6, 30});
  const auto jack = load_part(kParts / "jack.yaml");
  expect_well_formed(jack.mesh);
  expect_box(jack.mesh, {-20, -15, -20}, {20, 15, 0});
  const auto cd = load_part(kParts / "cd.yaml");
  expect_well_formed(cd.mesh);
  EXPECT_NEAR(cd.mesh.bounds.max().x(), 0.060f, 1e-6f);
  EXPECT_NEAR(cd.mesh.bounds.max().z(), 0.0012f, 1e-6f);
  EXPECT_GE(cd.mesh.triangles(), 96u * 8);
}

TEST(Parts, TheShippedFilesAreWhatTheScriptMakes) {
  test::TempDir dir;
  const std::string cmd = "python3 " VVS_SOURCE_DIR "/hw/models/parts/make_parts.py " +
                          dir.path().string() + " > /dev/null";
  if (std::system("python3 -c '' 2> /dev/null") != 0) GTEST_SKIP() << "python3 is not installed";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  for (const char* f :
       {"plug.obj", "plug.mtl", "plug.png", "jack.obj", "jack.png", "cd.obj", "cd.png"}) {
    std::ifstream a(kParts / f, std::ios::binary), b(dir.path() / f, std::ios::binary);
    const std::string sa((std::istreambuf_iterator<char>(a)), {});
    const std::string sb((std::istreambuf_iterator<char>(b)), {});
    EXPECT_FALSE(sa.empty()) << f;
    EXPECT_EQ(sa, sb) << f << " differs from what make_parts.py writes: run it and commit";
  }
}

TEST(Parts, StlAndPlyWithVertexColours) {
  test::TempDir dir;
  std::ofstream(dir.path() / "tetra.stl") << "solid t\n"
                                             "facet normal 0 0 -1\nouter loop\n"
                                             "vertex 0 0 0\nvertex 0 1 0\nvertex 1 0 0\n"
                                             "endloop\nendfacet\n"
                                             "facet normal 0 -1 0\nouter loop\n"
                                             "vertex 0 0 0\nvertex 1 0 0\nvertex 0 0 1\n"
                                             "endloop\nendfacet\nendsolid t\n";
  const Mesh stl = load_mesh(dir.path() / "tetra.stl", 0.01);  // cm
  EXPECT_EQ(stl.triangles(), 2u);
  EXPECT_NEAR(stl.bounds.max().x(), 0.01f, 1e-7f);
  EXPECT_TRUE(stl.uvs.empty());
  EXPECT_TRUE(stl.texture.empty());
  std::ofstream(dir.path() / "tri.ply")
      << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
         "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
         "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
         "0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n3 0 1 2\n";
  const Mesh ply = load_mesh(dir.path() / "tri.ply", 1.0);
  ASSERT_EQ(ply.colors.size(), 3u);
  EXPECT_NEAR(ply.colors[0].x(), 1.0f, 1e-3f);
  EXPECT_NEAR(ply.colors[1].y(), 1.0f, 1e-3f);
  EXPECT_NEAR(ply.colors[2].z(), 1.0f, 1e-3f);
}

TEST(Parts, BrokenInputGivesClearErrors) {
  test::TempDir dir;
  const auto error_of = [](const std::filesystem::path& p) -> std::string {
    try {
      load_part(p);
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  };
  std::ofstream(dir.path() / "a.yaml") << "name: a\nmesh: absent.obj\nunit: mm\n";
  EXPECT_NE(error_of(dir.path() / "a.yaml").find("no such mesh file"), std::string::npos);
  std::ofstream(dir.path() / "junk.stl") << "this is not a mesh\n";
  std::ofstream(dir.path() / "b.yaml") << "name: b\nmesh: junk.stl\nunit: mm\n";
  const auto junk = error_of(dir.path() / "b.yaml");
  EXPECT_NE(junk.find("b.yaml: mesh: "), std::string::npos) << junk;
  EXPECT_NE(junk.find("cannot be read as a mesh"), std::string::npos) << junk;
  std::ofstream(dir.path() / "c.yaml") << "name: c\nmesh: junk.stl\nunit: furlong\n";
  EXPECT_NE(error_of(dir.path() / "c.yaml").find("unit"), std::string::npos);
  std::ofstream(dir.path() / "d.yaml") << "name: d\nmesh: junk.stl\nunit: mm\ncolour: red\n";
  EXPECT_NE(error_of(dir.path() / "d.yaml").find("colour"), std::string::npos);
}

}  // namespace
}  // namespace vvs::parts
