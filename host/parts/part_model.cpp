#include "host/parts/part_model.hpp"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/config_reader.hpp"

namespace vvs::parts {

Mesh load_mesh(const std::filesystem::path& file, double metres_per_unit) {
  const std::string where = file.string();
  if (!std::filesystem::exists(file)) throw PartError(where + ": no such mesh file");
  Assimp::Importer importer;
  // Triangles only, shared vertices merged, the node hierarchy baked into the
  // vertices (a part is one rigid body), normals made where the file has none.
  const aiScene* scene = importer.ReadFile(
      file.string(), aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                         aiProcess_PreTransformVertices | aiProcess_GenSmoothNormals |
                         aiProcess_ValidateDataStructure | aiProcess_SortByPType);
  if (scene == nullptr || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) || scene->mNumMeshes == 0)
    throw PartError(where + ": cannot be read as a mesh (assimp: " + importer.GetErrorString() +
                    ")");
  Mesh m;
  const auto s = static_cast<float>(metres_per_unit);
  bool all_uv = true, all_color = true;
  for (unsigned k = 0; k < scene->mNumMeshes; ++k) {
    const aiMesh* am = scene->mMeshes[k];
    if (!(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE))
      continue;  // points, lines: not a surface
    all_uv = all_uv && am->HasTextureCoords(0);
    all_color = all_color && am->HasVertexColors(0);
  }
  for (unsigned k = 0; k < scene->mNumMeshes; ++k) {
    const aiMesh* am = scene->mMeshes[k];
    if (!(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    const auto base = static_cast<std::uint32_t>(m.positions.size());
    for (unsigned i = 0; i < am->mNumVertices; ++i) {
      const aiVector3D& p = am->mVertices[i];
      m.positions.emplace_back(p.x * s, p.y * s, p.z * s);
      m.bounds.extend(m.positions.back());
      const aiVector3D& n = am->mNormals[i];
      m.normals.push_back(Eigen::Vector3f(n.x, n.y, n.z).normalized());
      if (all_uv) m.uvs.emplace_back(am->mTextureCoords[0][i].x, am->mTextureCoords[0][i].y);
      if (all_color) {
        const aiColor4D& c = am->mColors[0][i];
        m.colors.emplace_back(c.r, c.g, c.b, c.a);
      }
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (unsigned i = 0; i < 3; ++i) m.indices.push_back(base + face.mIndices[i]);
    }
    if (am->mMaterialIndex < scene->mNumMaterials && m.texture.empty()) {
      const aiMaterial* mat = scene->mMaterials[am->mMaterialIndex];
      aiColor3D kd(0.7f, 0.7f, 0.7f);
      if (mat->Get(AI_MATKEY_COLOR_DIFFUSE, kd) == AI_SUCCESS) m.base_color = {kd.r, kd.g, kd.b};
      aiString tex;
      if (all_uv && mat->GetTexture(aiTextureType_DIFFUSE, 0, &tex) == AI_SUCCESS) {
        const auto path = file.parent_path() / tex.C_Str();
        cv::Mat bgr = cv::imread(path.string(), cv::IMREAD_COLOR);
        if (bgr.empty()) throw PartError(where + ": texture " + path.string() + " cannot be read");
        cv::cvtColor(bgr, m.texture, cv::COLOR_BGR2RGB);
      }
    }
  }
  if (m.indices.empty()) throw PartError(where + ": has no triangles");
  return m;
}

Part load_part(const std::filesystem::path& description) {
  auto doc = ConfigFile::load(description);
  auto root = doc.root();
  Part p;
  p.name = root.text("name");
  p.mesh_file = root.path("mesh");
  const auto unit = root.choice("unit", {"mm", "cm", "m", "inch"});
  const double per_unit = unit == "mm" ? 1e-3 : unit == "cm" ? 1e-2 : unit == "m" ? 1.0 : 0.0254;
  const double scale = root.number("scale", 1e-6, 1e6, 1.0);
  doc.finish();
  try {
    p.mesh = load_mesh(p.mesh_file, per_unit * scale);
  } catch (const PartError& e) {
    throw PartError(description.string() + ": mesh: " + e.what());
  }
  return p;
}

}  // namespace vvs::parts
