#pragma once
// A part the estimator tracks: its mesh (STL, OBJ or PLY through assimp, with
// vertex colours or one diffuse texture), in metres in the part's own frame,
// from a small description file (hw/models/parts/*.yaml: name, mesh, unit, scale).
// Set-up only (loading throws); the result is plain data the renderer uploads.
//
// Texture coordinates keep assimp's (OpenGL's) convention, v = 0 at the
// bottom of the image; `texture` is stored as OpenCV loads it (row 0 at the
// top), RGB, 8 bit.

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace vvs::parts {

struct Mesh {
  std::vector<Eigen::Vector3f> positions;        // metres
  std::vector<Eigen::Vector3f> normals;          // unit length, one per position
  std::vector<Eigen::Vector2f> uvs;              // empty without texture coordinates
  std::vector<Eigen::Vector4f> colors;           // empty without vertex colours (RGBA, 0..1)
  std::vector<std::uint32_t> indices;            // triangles, 3 per face
  cv::Mat texture;                               // CV_8UC3 RGB; empty without a texture
  Eigen::Vector3f base_color{0.7f, 0.7f, 0.7f};  // the material's diffuse colour
  Eigen::AlignedBox3f bounds;

  std::size_t triangles() const { return indices.size() / 3; }
};

struct Part {
  std::string name;
  std::filesystem::path mesh_file;
  Mesh mesh;
};

class PartError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// `metres_per_unit` scales the file's coordinates (0.001 for a mesh in mm).
Mesh load_mesh(const std::filesystem::path& file, double metres_per_unit);

// Reads a part description (strict YAML; errors name the file and key).
Part load_part(const std::filesystem::path& description);

}  // namespace vvs::parts
