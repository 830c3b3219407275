#pragma once
// ViSP CAD models (.cao, format "V1") of the parts, for the ViSP peer benchmark
// (tests/bench/visp_track.cpp): 3D points, then lines, faces from lines, faces
// from points, cylinders and circles; metres, in the part's own frame.
//
// ViSP's edge tracker follows every edge of every visible face, so a face must
// be a whole planar polygon, not the triangles of a mesh (the diagonal of a
// quad is no edge in the image). cao_model() welds the mesh's vertices, merges
// coplanar triangles (same plane, same side) into polygons, follows their
// outlines (T-junctions between neighbouring triangles split, collinear
// vertices dropped) and writes each outline as one face, counter-clockwise
// seen from outside (ViSP's back-face test: Newell normal towards the camera).
// A hole in a face (the jack's socket mouth, the CD's centre hole) cannot be
// a ViSP face: the outer outline is the face and each hole outline is a face
// of its own, named "hole<k>", coplanar and facing the same way, so that its
// edges are tracked with the face; a tracker may exclude hole faces from KLT
// by name. Curved surfaces stay the mesh's facets (the CD's rim is 96 quads,
// its outline a 96-gon): nothing is fitted, only exact coplanarity is merged.
// Set-up code (allocates; writing throws).

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "host/parts/part_model.hpp"

namespace vvs::synth {

struct CaoFace {
  std::vector<int> points;  // indices into CaoModel::points, counter-clockwise from outside
  std::string name;         // "face<k>" or "hole<k>"
};

struct CaoModel {
  std::vector<Eigen::Vector3d> points;  // metres, part frame; only points that faces use
  std::vector<CaoFace> faces;
};

// Polygon faces of `mesh` (see above). Triangles with no area are skipped;
// the triangles' winding is taken from the mesh's normals where it has them.
CaoModel cao_model(const parts::Mesh& mesh);

// The .cao text; `title` goes into the first comment line.
std::string cao_text(const CaoModel& model, const std::string& title);

// cao_text(cao_model(mesh)) into `file` (atomically; throws std::system_error).
void write_cao(const parts::Mesh& mesh, const std::filesystem::path& file,
               const std::string& title);

}  // namespace vvs::synth
