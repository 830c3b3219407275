#include "host/capture/sequence.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "common/atomic_file.hpp"
#include "common/config_reader.hpp"

namespace vvs::capture {

std::filesystem::path frame_path(const std::filesystem::path& dir, const char* camera, int frame) {
  char name[32];
  std::snprintf(name, sizeof name, "%06d.png", frame);
  return dir / camera / name;
}

void write_sequence_yaml(const std::filesystem::path& dir, const SequenceInfo& info) {
  std::ostringstream y;
  y << "# vvs synthetic stereo sequence (docs/sequences.md)\n"
    << "name: " << info.name << "\nmotion: " << info.motion << "\ncalibration: rig.yaml\n"
    << "fps: " << info.fps << "\nframes: " << info.frames << "\nnoise_left: " << info.noise_left
    << "\nnoise_right: " << info.noise_right
    << "\nillumination_change: " << (info.illumination_change ? "true" : "false")
    << "\nocclusion: " << (info.occlusion ? "true" : "false") << "\nparts:\n";
  for (const auto& p : info.parts)
    y << "  - name: " << p.name << "\n    description: " << p.description.string()
      << "\n    role: \"" << p.role << "\"\n";
  write_file_atomically(dir / "sequence.yaml", y.str());
}

std::string poses_csv_header() {
  return "frame,time_s,part,x_m,y_m,z_m,qw,qx,qy,qz\n";
}

std::string poses_csv_lines(const SequenceInfo& info, const FrameTruth& t) {
  std::string out;
  char line[256];
  for (std::size_t i = 0; i < t.camera_T_part.size() && i < info.parts.size(); ++i) {
    const Eigen::Quaterniond q(t.camera_T_part[i].linear());
    const Eigen::Vector3d p = t.camera_T_part[i].translation();
    std::snprintf(line, sizeof line, "%d,%.6f,%s,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f\n", t.frame,
                  t.time_s, info.parts[i].name.c_str(), p.x(), p.y(), p.z(), q.w(), q.x(), q.y(),
                  q.z());
    out += line;
  }
  return out;
}

SequenceReader::SequenceReader(const std::filesystem::path& dir) : dir_(dir) {
  const auto file = dir / "sequence.yaml";
  try {
    auto doc = ConfigFile::load(file);
    auto root = doc.root();
    info_.name = root.text("name");
    info_.motion = root.text("motion", "");
    info_.calibration = root.path("calibration");
    info_.fps = root.number("fps", 0.1, 10000);
    info_.frames = static_cast<int>(root.integer("frames", 1, 10'000'000));
    info_.noise_left = root.number("noise_left", 0, 255, 0);
    info_.noise_right = root.number("noise_right", 0, 255, 0);
    info_.illumination_change = root.boolean("illumination_change", false);
    info_.occlusion = root.boolean("occlusion", false);
    for (auto p : root.sections("parts", 1, 16))
      info_.parts.push_back({p.text("name"), p.path("description"), p.text("role", "")});
    doc.finish();
  } catch (const ConfigError& e) {
    throw SequenceError(e.what());
  }
  try {
    rig_ = camera::load_stereo_calibration(info_.calibration);
  } catch (const std::exception& e) {
    throw SequenceError(file.string() + ": calibration: " + e.what());
  }
  const auto csv = dir / "poses.csv";
  std::ifstream in(csv);
  if (!in) return;  // a sequence without ground truth (a recording)
  std::string line;
  std::getline(in, line);
  if (line + "\n" != poses_csv_header())
    throw SequenceError(csv.string() + ":1: expected the header " + poses_csv_header());
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    std::stringstream s(line);
    std::string cell[10];
    for (auto& c : cell) std::getline(s, c, ',');
    try {
      const int frame = std::stoi(cell[0]);
      const int part = part_index(cell[2]);
      if (frame < 0 || part < 0) throw std::invalid_argument("frame or part");
      if (truth_.size() <= static_cast<std::size_t>(frame))
        truth_.resize(static_cast<std::size_t>(frame) + 1);
      FrameTruth& t = truth_[static_cast<std::size_t>(frame)];
      t.frame = frame;
      t.time_s = std::stod(cell[1]);
      t.camera_T_part.resize(info_.parts.size(), Eigen::Isometry3d::Identity());
      Eigen::Isometry3d x = Eigen::Isometry3d::Identity();
      x.translation() = Eigen::Vector3d(std::stod(cell[3]), std::stod(cell[4]), std::stod(cell[5]));
      x.linear() = Eigen::Quaterniond(std::stod(cell[6]), std::stod(cell[7]), std::stod(cell[8]),
                                      std::stod(cell[9]))
                       .normalized()
                       .toRotationMatrix();
      t.camera_T_part[static_cast<std::size_t>(part)] = x;
    } catch (const std::exception&) {
      throw SequenceError(csv.string() + ":" + std::to_string(n) + ": not a pose line: " + line);
    }
  }
}

int SequenceReader::part_index(const std::string& name) const {
  for (std::size_t i = 0; i < info_.parts.size(); ++i)
    if (info_.parts[i].name == name) return static_cast<int>(i);
  return -1;
}

void SequenceReader::images(int frame, cv::Mat& left, cv::Mat& right) const {
  for (auto [camera, out] : {std::pair{"left", &left}, std::pair{"right", &right}}) {
    const auto p = frame_path(dir_, camera, frame);
    *out = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
    if (out->empty()) throw SequenceError(p.string() + ": missing or not an image");
  }
}

bool SequenceReader::truth(int frame, FrameTruth& out) const {
  if (frame < 0 || static_cast<std::size_t>(frame) >= truth_.size() ||
      truth_[static_cast<std::size_t>(frame)].camera_T_part.empty())
    return false;
  out = truth_[static_cast<std::size_t>(frame)];
  return true;
}

}  // namespace vvs::capture
