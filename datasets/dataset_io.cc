#include "datasets/dataset_io.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>
#include <system_error>
#include <utility>

#include "core/check.h"
#include "core/yaml.h"

namespace tp {
namespace {

namespace fs = std::filesystem;

constexpr int kFormatVersion = 1;
constexpr const char* kFormatName = "tp-dataset";
// A unit quaternion is accepted when | |q| - 1 | is at most this: a 17-digit text round trip keeps
// |q| within ~1e-16 of 1, while a hand-edited or corrupted line is off by far more.
constexpr double kUnitQuaternionTolerance = 1e-6;
// OpenCV's YAML parser fails on scalars longer than 4096 characters; stay below with the quotes.
constexpr size_t kMaxYamlStringLength = 4000;
// Largest PFM side accepted; guards the size computation against absurd headers.
constexpr int64_t kMaxPfmSide = 1 << 20;

std::string JoinPath(const std::string& a, const std::string& b) {
  return (fs::path(a) / b).string();
}

std::string FrameFileName(int64_t index, const char* ext) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06lld.%s", static_cast<long long>(index), ext);
  return buf;
}

std::string FormatDouble(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

std::string SizeString(const cv::Mat& m) {
  return std::to_string(m.cols) + "x" + std::to_string(m.rows);
}

std::string TypeName(int type) { return cv::typeToString(type); }

// A double-quoted YAML scalar that OpenCV's FileStorage parser reads back unchanged.
std::string YamlQuote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        out += c;
    }
  }
  return out + "\"";
}

std::vector<std::string> SplitWhitespace(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream ss(line);
  std::string tok;
  while (ss >> tok) out.push_back(tok);
  return out;
}

bool ParseInt64(const std::string& s, int64_t* v) {
  const char* end = s.data() + s.size();
  auto r = std::from_chars(s.data(), end, *v);
  return r.ec == std::errc() && r.ptr == end;
}

bool ParseDouble(const std::string& s, double* v) {
  const char* end = s.data() + s.size();
  auto r = std::from_chars(s.data(), end, *v);
  return r.ec == std::errc() && r.ptr == end;
}

// Splits text into lines (without '\n'; a trailing '\r' is dropped).
std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::string::size_type start = 0;
  while (start < text.size()) {
    std::string::size_type nl = text.find('\n', start);
    if (nl == std::string::npos) nl = text.size();
    std::string line = text.substr(start, nl - start);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(std::move(line));
    start = nl + 1;
  }
  return lines;
}

bool IsBlankOrComment(const std::string& line) {
  const auto p = line.find_first_not_of(" \t");
  return p == std::string::npos || line[p] == '#';
}

// Camera and pose stream names become folder and file names.
bool IsValidPathComponent(const std::string& s) {
  if (s.empty() || s[0] == '.') return false;
  for (char c : s)
    if (c == '/' || c == '\\' || c == '\n' || c == '\r' || c == '\0') return false;
  return true;
}

// Checks what both the reader and the writer require of the info; `where(field)` names a field.
template <typename Where>
void ValidateInfo(const DatasetInfo& info, const Where& where) {
  auto check_length = [&](const std::string& s, const std::string& field) {
    TP_THROW_UNLESS(YamlQuote(s).size() <= kMaxYamlStringLength,
                    where(field) << ": text of " << s.size()
                                 << " characters is too long for dataset.yaml (at most about "
                                 << kMaxYamlStringLength << ")");
  };
  check_length(info.name, "name");
  check_length(info.description, "description");
  for (size_t i = 0; i < info.objects.size(); ++i)
    check_length(info.objects[i].name, "objects[" + std::to_string(i) + "].name");
  TP_THROW_UNLESS(std::isfinite(info.fps) && info.fps > 0,
                  where("fps") << ": must be a positive number, got " << info.fps);
  TP_THROW_UNLESS(info.num_frames >= 0, where("num_frames")
                                            << ": must be >= 0, got " << info.num_frames);
  TP_THROW_UNLESS(!info.cameras.empty(), where("cameras") << ": must list at least one camera");
  std::set<std::string> cams;
  for (size_t i = 0; i < info.cameras.size(); ++i) {
    const std::string& c = info.cameras[i];
    const std::string field = "cameras[" + std::to_string(i) + "]";
    TP_THROW_UNLESS(
        IsValidPathComponent(c) && c != "poses",
        where(field)
            << ": camera name '" << c
            << "' cannot be a folder name (empty, starts with '.', contains '/', or is 'poses')");
    TP_THROW_UNLESS(cams.insert(c).second, where(field)
                                               << ": camera '" << c << "' is listed twice");
  }
  std::set<int> ids;
  for (size_t i = 0; i < info.objects.size(); ++i) {
    const DatasetObject& o = info.objects[i];
    const std::string field = "objects[" + std::to_string(i) + "].id";
    TP_THROW_UNLESS(o.id >= 1 && o.id <= 255, where(field)
                                                  << ": object id " << o.id << " is not in 1..255");
    TP_THROW_UNLESS(ids.insert(o.id).second, where(field)
                                                 << ": object id " << o.id << " is used twice");
  }
  std::set<std::string> streams;
  for (size_t i = 0; i < info.pose_streams.size(); ++i) {
    const std::string& s = info.pose_streams[i];
    const std::string field = "pose_streams[" + std::to_string(i) + "]";
    TP_THROW_UNLESS(IsValidPathComponent(s),
                    where(field) << ": pose stream name '" << s << "' cannot be a file name");
    TP_THROW_UNLESS(streams.insert(s).second, where(field)
                                                  << ": pose stream '" << s << "' is listed twice");
  }
}

std::string DatasetInfoToYaml(const DatasetInfo& info) {
  std::ostringstream y;
  y << "# tp dataset description (datasets/README.md)\n";
  y << "format: " << kFormatName << "\n";
  y << "version: " << kFormatVersion << "\n";
  y << "name: " << YamlQuote(info.name) << "\n";
  y << "fps: " << FormatDouble(info.fps) << "\n";
  y << "num_frames: " << info.num_frames << "\n";
  y << "cameras: [";
  for (size_t i = 0; i < info.cameras.size(); ++i)
    y << (i ? ", " : "") << YamlQuote(info.cameras[i]);
  y << "]\n";
  y << "has_depth: " << (info.has_depth ? "true" : "false") << "\n";
  y << "has_masks: " << (info.has_masks ? "true" : "false") << "\n";
  if (info.objects.empty()) {
    y << "objects: []\n";
  } else {
    y << "objects:\n";
    for (const DatasetObject& o : info.objects)
      y << "  - id: " << o.id << "\n    name: " << YamlQuote(o.name) << "\n";
  }
  y << "pose_streams: [";
  for (size_t i = 0; i < info.pose_streams.size(); ++i)
    y << (i ? ", " : "") << YamlQuote(info.pose_streams[i]);
  y << "]\n";
  y << "description: " << YamlQuote(info.description) << "\n";
  return y.str();
}

bool HostIsLittleEndian() {
  const uint32_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

// Re-throws an InputError with the camera and frame appended.
[[noreturn]] void RethrowWithFrame(const InputError& e, const std::string& camera, int64_t index) {
  TP_THROW(e.what() << " (camera '" << camera << "', frame " << index << ")");
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// PFM

void WritePfm(const std::string& path, const cv::Mat& image_32f) {
  TP_THROW_UNLESS(!image_32f.empty(), path << ": cannot write an empty image as PFM");
  TP_THROW_UNLESS(image_32f.type() == CV_32FC1,
                  path << ": PFM needs a CV_32FC1 image, got " << TypeName(image_32f.type()));
  const bool little = HostIsLittleEndian();
  std::string data = "Pf\n" + std::to_string(image_32f.cols) + " " +
                     std::to_string(image_32f.rows) + "\n" + (little ? "-1" : "1") + "\n";
  const size_t header = data.size();
  const size_t row_bytes = static_cast<size_t>(image_32f.cols) * sizeof(float);
  data.resize(header + row_bytes * image_32f.rows);
  for (int r = 0; r < image_32f.rows; ++r) {
    // Bottom row first.
    std::memcpy(&data[header + row_bytes * (image_32f.rows - 1 - r)], image_32f.ptr<float>(r),
                row_bytes);
  }
  WriteTextFile(path, data);
}

cv::Mat ReadPfm(const std::string& path) { return ParsePfm(ReadTextFile(path), path); }

cv::Mat ParsePfm(const std::string& data, const std::string& path) {
  size_t pos = 0;
  auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
  auto token = [&](const char* what) {
    while (pos < data.size() && is_space(data[pos])) ++pos;
    const size_t start = pos;
    while (pos < data.size() && !is_space(data[pos]) && pos - start < 64) ++pos;
    TP_THROW_UNLESS(pos > start && pos < data.size() && is_space(data[pos]),
                    path << ": malformed PFM header: cannot read the " << what);
    return data.substr(start, pos - start);
  };
  TP_THROW_UNLESS(data.size() >= 2 && data[0] == 'P',
                  path << ": not a PFM file (does not start with 'Pf')");
  const std::string magic = token("magic");
  TP_THROW_UNLESS(
      magic != "PF",
      path << ": is a 3-channel (colour, 'PF') PFM; only greyscale 'Pf' PFM is supported");
  TP_THROW_UNLESS(magic == "Pf",
                  path << ": not a PFM file (magic '" << magic << "', expected 'Pf')");
  int64_t w = 0, h = 0;
  const std::string ws = token("width"), hs = token("height");
  TP_THROW_UNLESS(ParseInt64(ws, &w) && ParseInt64(hs, &h) && w > 0 && h > 0 && w <= kMaxPfmSide &&
                      h <= kMaxPfmSide,
                  path << ": malformed PFM header: size '" << ws << " " << hs
                       << "' (expected positive width and height)");
  const std::string ss = token("scale");
  double scale = 0;
  TP_THROW_UNLESS(ParseDouble(ss, &scale) && std::isfinite(scale) && scale != 0,
                  path << ": malformed PFM header: scale '" << ss
                       << "' (expected a non-zero number; negative = little endian)");
  ++pos;  // exactly one whitespace character ends the header
  const size_t expected = static_cast<size_t>(w) * static_cast<size_t>(h) * sizeof(float);
  const size_t have = data.size() - pos;
  TP_THROW_UNLESS(have >= expected, path << ": truncated PFM: header says " << w << "x" << h << " ("
                                         << expected << " bytes of data) but the file has " << have
                                         << " bytes after the header");
  TP_THROW_UNLESS(have == expected, path << ": malformed PFM: " << (have - expected)
                                         << " unexpected bytes after the " << w << "x" << h
                                         << " image data");
  const bool file_little = scale < 0;
  const bool swap = file_little != HostIsLittleEndian();
  cv::Mat out(static_cast<int>(h), static_cast<int>(w), CV_32FC1);
  const size_t row_bytes = static_cast<size_t>(w) * sizeof(float);
  for (int r = 0; r < out.rows; ++r) {
    const char* src = data.data() + pos + row_bytes * (out.rows - 1 - r);
    unsigned char* dst = out.ptr<unsigned char>(r);
    if (!swap) {
      std::memcpy(dst, src, row_bytes);
    } else {
      for (size_t i = 0; i < row_bytes; i += 4) {
        dst[i] = src[i + 3];
        dst[i + 1] = src[i + 2];
        dst[i + 2] = src[i + 1];
        dst[i + 3] = src[i];
      }
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Pose streams

void WritePoseStream(const std::string& path, const PoseStream& stream) {
  std::ostringstream out;
  out << "# " << (stream.name.empty() ? fs::path(path).stem().string() : stream.name)
      << ": frame_index timestamp_s tx ty tz qx qy qz qw\n";
  for (const TimedPose& p : stream.poses) {
    const Eigen::Quaterniond& q = p.pose.rotation;
    const Eigen::Vector3d& t = p.pose.translation;
    out << p.frame_index << " " << FormatDouble(p.timestamp_s) << " " << FormatDouble(t.x()) << " "
        << FormatDouble(t.y()) << " " << FormatDouble(t.z()) << " " << FormatDouble(q.x()) << " "
        << FormatDouble(q.y()) << " " << FormatDouble(q.z()) << " " << FormatDouble(q.w()) << "\n";
  }
  WriteTextFile(path, out.str());
}

PoseStream ReadPoseStream(const std::string& path) {
  return ParsePoseStream(ReadTextFile(path), path);
}

PoseStream ParsePoseStream(const std::string& text, const std::string& path) {
  const std::vector<std::string> lines = SplitLines(text);
  PoseStream stream;
  const std::string kHeaderTail = ": frame_index timestamp_s";
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string& line = lines[i];
    const size_t line_no = i + 1;
    if (IsBlankOrComment(line)) {
      if (stream.name.empty() && line.rfind("# ", 0) == 0) {
        const size_t p = line.find(kHeaderTail);
        if (p != std::string::npos && p > 2) stream.name = line.substr(2, p - 2);
      }
      continue;
    }
    const std::vector<std::string> tok = SplitWhitespace(line);
    TP_THROW_UNLESS(tok.size() == 9, path
                                         << ":" << line_no
                                         << ": expected 9 values (frame_index timestamp_s tx ty tz "
                                            "qx qy qz qw), got "
                                         << tok.size());
    TimedPose tp;
    TP_THROW_UNLESS(
        ParseInt64(tok[0], &tp.frame_index) && tp.frame_index >= 0,
        path << ":" << line_no << ": frame_index '" << tok[0] << "' is not a non-negative integer");
    double v[8];
    static const char* kNames[8] = {"timestamp_s", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};
    for (int k = 0; k < 8; ++k) {
      TP_THROW_UNLESS(ParseDouble(tok[k + 1], &v[k]) && std::isfinite(v[k]),
                      path << ":" << line_no << ": " << kNames[k] << " '" << tok[k + 1]
                           << "' is not a finite number");
    }
    tp.timestamp_s = v[0];
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);  // (w, x, y, z)
    const double norm_error = std::abs(q.norm() - 1.0);
    TP_THROW_UNLESS(
        norm_error <= kUnitQuaternionTolerance,
        path << ":" << line_no << ": quaternion is not unit (|q| - 1 = " << q.norm() - 1.0 << ")");
    // Stored as read (not renormalised) so that a write/read round trip is bit-exact.
    tp.pose.rotation = q;
    tp.pose.translation = Eigen::Vector3d(v[1], v[2], v[3]);
    stream.poses.push_back(tp);
  }
  if (stream.name.empty()) stream.name = fs::path(path).stem().string();
  return stream;
}

// ---------------------------------------------------------------------------------------------
// dataset.yaml

DatasetInfo ReadDatasetInfo(const std::string& path) {
  return ParseDatasetInfo(ReadTextFile(path), path);
}

DatasetInfo ParseDatasetInfo(const std::string& text, const std::string& path) {
  const YamlReader reader = YamlReader::FromString(text, path);
  const YamlNode root = YamlNode::Root(reader);
  const std::string format = root.GetString("format");
  TP_THROW_UNLESS(format == kFormatName, root["format"].Location() << ": expected '" << kFormatName
                                                                   << "', got '" << format << "'");
  const int version = root.GetInt("version");
  TP_THROW_UNLESS(version == kFormatVersion,
                  root["version"].Location() << ": unsupported version " << version
                                             << " (this reader knows " << kFormatVersion << ")");
  DatasetInfo info;
  info.name = root.GetString("name");
  info.fps = root.GetDouble("fps");
  info.num_frames = root.GetInt("num_frames");
  const YamlNode cams = root.Required("cameras");
  TP_THROW_UNLESS(cams.IsSeq(), cams.Location() << ": expected a list of camera names");
  info.cameras = cams.AsStrings();
  info.has_depth = root.GetBool("has_depth", false);
  info.has_masks = root.GetBool("has_masks", false);
  if (root.Has("objects")) {
    const YamlNode objs = root["objects"];
    TP_THROW_UNLESS(objs.IsSeq(), objs.Location() << ": expected a list of {id, name}");
    for (int i = 0; i < objs.size(); ++i) {
      const YamlNode o = objs.At(i);
      info.objects.push_back({o.GetInt("id"), o.GetString("name")});
    }
  }
  if (root.Has("pose_streams")) info.pose_streams = root["pose_streams"].AsStrings();
  info.description = root.GetString("description", "");
  ValidateInfo(info, [&](const std::string& field) { return path + ": " + field; });
  return info;
}

void WriteDatasetInfo(const DatasetInfo& info, const std::string& path) {
  ValidateInfo(info, [&](const std::string& field) { return path + ": " + field; });
  WriteTextFile(path, DatasetInfoToYaml(info));
}

// ---------------------------------------------------------------------------------------------
// DatasetWriter

DatasetWriter::DatasetWriter(const std::string& root, const Rig& rig, DatasetInfo info,
                             bool overwrite)
    : root_(root), rig_(rig), info_(std::move(info)) {
  TP_THROW_UNLESS(!root_.empty(), "DatasetWriter: empty root folder");
  ValidateInfo(info_, [&](const std::string& field) { return root_ + ": dataset info " + field; });
  for (size_t i = 0; i < info_.cameras.size(); ++i) {
    TP_THROW_UNLESS(rig_.TryFindCamera(info_.cameras[i]).has_value(),
                    root_ << ": dataset info cameras[" << i << "]: camera '" << info_.cameras[i]
                          << "' is not in rig '" << rig_.name() << "'");
  }
  std::error_code ec;
  if (fs::exists(root_, ec)) {
    TP_THROW_UNLESS(fs::is_directory(root_, ec), root_ << ": exists and is not a folder");
    if (!fs::is_empty(root_, ec)) {
      TP_THROW_UNLESS(overwrite, root_
                                     << ": folder is not empty; refusing to write a dataset there "
                                        "(pass overwrite to replace the dataset in it)");
      // Remove only what this format owns, never unrelated files.
      for (const std::string& name :
           {std::string("dataset.yaml"), std::string("rig.yaml"), std::string("poses")})
        fs::remove_all(JoinPath(root_, name), ec);
      for (const std::string& cam : info_.cameras) fs::remove_all(JoinPath(root_, cam), ec);
    }
  }
  fs::create_directories(root_, ec);
  TP_THROW_UNLESS(!ec, root_ << ": cannot create folder: " << ec.message());
  WriteRig(rig_, JoinPath(root_, "rig.yaml"));
  for (const std::string& cam : info_.cameras) {
    const std::string dir = JoinPath(JoinPath(root_, cam), "image");
    fs::create_directories(dir, ec);
    TP_THROW_UNLESS(!ec, dir << ": cannot create folder: " << ec.message());
    const std::string ts_path = JoinPath(JoinPath(root_, cam), "timestamps.txt");
    std::ofstream& out = timestamps_[cam];
    out.open(ts_path, std::ios::binary | std::ios::trunc);
    TP_THROW_UNLESS(out.good(), ts_path << ": cannot open for writing");
    out << "# frame_index timestamp_s\n";
    out.flush();
    TP_THROW_UNLESS(out.good(), ts_path << ": write error");
  }
  for (const std::string& s : info_.pose_streams) poses_[s].name = s;
  info_.num_frames = 0;
  info_.has_depth = false;
  info_.has_masks = false;
  // A readable (empty) dataset from the start; pose files only exist after Close().
  DatasetInfo partial = info_;
  partial.pose_streams.clear();
  WriteDatasetInfo(partial, JoinPath(root_, "dataset.yaml"));
}

DatasetWriter::~DatasetWriter() {
  try {
    Close();
  } catch (const std::exception& e) {
    std::cerr << "DatasetWriter(" << root_ << "): error while closing: " << e.what() << std::endl;
  }
}

void DatasetWriter::Write(const FrameSet& frames) {
  TP_THROW_UNLESS(!closed_, root_ << ": DatasetWriter::Write after Close");
  const int64_t index = info_.num_frames;
  TP_THROW_UNLESS(frames.index == index, root_ << ": frame " << frames.index
                                               << ": expected the next frame index, " << index);
  // Validate everything before writing anything, so that a rejected set leaves the dataset intact.
  std::map<std::string, const Frame*> by_camera;
  for (const Frame& f : frames.frames) {
    const std::string& cam = f.camera_name;
    TP_THROW_UNLESS(rig_.TryFindCamera(cam).has_value(),
                    root_ << ": frame " << index << ", camera '" << cam << "': not in rig '"
                          << rig_.name() << "'");
    TP_THROW_UNLESS(timestamps_.count(cam) != 0, root_ << ": frame " << index << ", camera '" << cam
                                                       << "': not one of the dataset's cameras");
    TP_THROW_UNLESS(
        by_camera.emplace(cam, &f).second,
        root_ << ": frame " << index << ", camera '" << cam << "': appears twice in the frame set");
    TP_THROW_UNLESS(f.frame_index == -1 || f.frame_index == index,
                    root_ << ": frame " << index << ", camera '" << cam << "': frame_index is "
                          << f.frame_index);
    TP_THROW_UNLESS(std::isfinite(f.timestamp_s), root_ << ": frame " << index << ", camera '"
                                                        << cam << "': timestamp is not finite");
    const PinholeCamera& pc = rig_.camera(rig_.FindCamera(cam)).camera;
    auto where = [&] {
      return root_ + ": frame " + std::to_string(index) + ", camera '" + cam + "': ";
    };
    TP_THROW_UNLESS(!f.image.empty(), where() << "image is empty");
    TP_THROW_UNLESS(f.image.type() == CV_8UC3, where()
                                                   << "image type is " << TypeName(f.image.type())
                                                   << ", expected CV_8UC3");
    TP_THROW_UNLESS(f.image.cols == pc.width() && f.image.rows == pc.height(),
                    where() << "image is " << SizeString(f.image) << ", expected " << pc.width()
                            << "x" << pc.height());
    if (!f.depth.empty()) {
      TP_THROW_UNLESS(f.depth.type() == CV_32FC1, where() << "depth type is "
                                                          << TypeName(f.depth.type())
                                                          << ", expected CV_32FC1");
      TP_THROW_UNLESS(
          f.depth.size() == f.image.size(),
          where() << "depth is " << SizeString(f.depth) << ", expected " << SizeString(f.image));
    }
    if (!f.mask.empty()) {
      TP_THROW_UNLESS(f.mask.type() == CV_8UC1, where()
                                                    << "mask type is " << TypeName(f.mask.type())
                                                    << ", expected CV_8UC1");
      TP_THROW_UNLESS(f.mask.size() == f.image.size(), where()
                                                           << "mask is " << SizeString(f.mask)
                                                           << ", expected " << SizeString(f.image));
    }
  }
  for (const std::string& cam : info_.cameras) {
    TP_THROW_UNLESS(by_camera.count(cam) != 0, root_ << ": frame " << index << ", camera '" << cam
                                                     << "': missing from the frame set");
  }

  const std::vector<int> png_params = {cv::IMWRITE_PNG_COMPRESSION, 3};
  for (const std::string& cam : info_.cameras) {
    const Frame& f = *by_camera.at(cam);
    const std::string cam_dir = JoinPath(root_, cam);
    auto write_png = [&](const std::string& sub, const cv::Mat& m) {
      const std::string dir = JoinPath(cam_dir, sub);
      std::error_code ec;
      fs::create_directories(dir, ec);
      TP_THROW_UNLESS(!ec, dir << ": cannot create folder: " << ec.message());
      const std::string path = JoinPath(dir, FrameFileName(index, "png"));
      bool ok = false;
      try {
        ok = cv::imwrite(path, m, png_params);
      } catch (const cv::Exception& e) {
        TP_THROW(path << ": cannot write (camera '" << cam << "', frame " << index
                      << "): " << e.err);
      }
      TP_THROW_UNLESS(ok, path << ": cannot write (camera '" << cam << "', frame " << index << ")");
    };
    write_png("image", f.image);
    if (!f.depth.empty()) {
      const std::string dir = JoinPath(cam_dir, "depth");
      std::error_code ec;
      fs::create_directories(dir, ec);
      TP_THROW_UNLESS(!ec, dir << ": cannot create folder: " << ec.message());
      WritePfm(JoinPath(dir, FrameFileName(index, "pfm")), f.depth);
      info_.has_depth = true;
    }
    if (!f.mask.empty()) {
      write_png("mask", f.mask);
      info_.has_masks = true;
    }
  }
  for (const std::string& cam : info_.cameras) {
    std::ofstream& out = timestamps_.at(cam);
    out << index << " " << FormatDouble(by_camera.at(cam)->timestamp_s) << "\n";
    out.flush();
    TP_THROW_UNLESS(out.good(), JoinPath(JoinPath(root_, cam), "timestamps.txt")
                                    << ": write error (frame " << index << ")");
  }
  info_.num_frames = index + 1;
  DatasetInfo partial = info_;
  partial.pose_streams.clear();
  WriteDatasetInfo(partial, JoinPath(root_, "dataset.yaml"));
}

void DatasetWriter::AddPose(const std::string& stream_name, const TimedPose& pose) {
  TP_THROW_UNLESS(!closed_, root_ << ": DatasetWriter::AddPose after Close");
  TP_THROW_UNLESS(IsValidPathComponent(stream_name),
                  root_ << ": pose stream name '" << stream_name << "' cannot be a file name");
  auto it = poses_.find(stream_name);
  if (it == poses_.end()) {
    it = poses_.emplace(stream_name, PoseStream{stream_name, {}}).first;
    info_.pose_streams.push_back(stream_name);
  }
  it->second.poses.push_back(pose);
}

void DatasetWriter::Close() {
  if (closed_) return;
  closed_ = true;
  for (auto& [cam, out] : timestamps_) {
    out.close();
    TP_THROW_UNLESS(!out.fail(), JoinPath(JoinPath(root_, cam), "timestamps.txt")
                                     << ": error on close");
  }
  if (!poses_.empty()) {
    const std::string dir = JoinPath(root_, "poses");
    std::error_code ec;
    fs::create_directories(dir, ec);
    TP_THROW_UNLESS(!ec, dir << ": cannot create folder: " << ec.message());
    for (const auto& [name, stream] : poses_) WritePoseStream(JoinPath(dir, name + ".txt"), stream);
  }
  WriteDatasetInfo(info_, JoinPath(root_, "dataset.yaml"));
}

// ---------------------------------------------------------------------------------------------
// DatasetReader

std::vector<double> ParseTimestamps(const std::string& text, const std::string& path) {
  const std::vector<std::string> lines = SplitLines(text);
  std::vector<double> ts;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (IsBlankOrComment(lines[i])) continue;
    const std::vector<std::string> tok = SplitWhitespace(lines[i]);
    int64_t idx = -1;
    double t = 0;
    TP_THROW_UNLESS(
        tok.size() == 2 && ParseInt64(tok[0], &idx) && ParseDouble(tok[1], &t) && std::isfinite(t),
        path << ":" << i + 1 << ": expected 'frame_index timestamp_s', got '" << lines[i] << "'");
    TP_THROW_UNLESS(idx == static_cast<int64_t>(ts.size()),
                    path << ":" << i + 1 << ": frame index " << idx << ", expected " << ts.size()
                         << " (indices must run 0, 1, 2, ...)");
    ts.push_back(t);
  }
  return ts;
}

DatasetReader::DatasetReader(const std::string& root) : root_(root) {
  TP_THROW_UNLESS(fs::is_directory(root_), root_ << ": dataset folder not found");
  const std::string info_path = JoinPath(root_, "dataset.yaml");
  TP_THROW_UNLESS(fs::exists(info_path), info_path << ": file not found (not a dataset folder?)");
  info_ = ReadDatasetInfo(info_path);
  const std::string rig_path = JoinPath(root_, "rig.yaml");
  rig_ = ReadRig(rig_path);
  for (size_t i = 0; i < info_.cameras.size(); ++i) {
    TP_THROW_UNLESS(rig_.TryFindCamera(info_.cameras[i]).has_value(),
                    info_path << ": cameras[" << i << "]: camera '" << info_.cameras[i]
                              << "' is not in " << rig_path);
  }
  for (const std::string& cam : info_.cameras) {
    const std::string path = JoinPath(JoinPath(root_, cam), "timestamps.txt");
    std::vector<double>& ts = timestamps_[cam];
    ts = ParseTimestamps(ReadTextFile(path), path);
    TP_THROW_UNLESS(static_cast<int64_t>(ts.size()) == info_.num_frames,
                    path << ": has " << ts.size() << " frames, " << info_path
                         << " says num_frames: " << info_.num_frames);
  }
}

double DatasetReader::timestamp(int64_t index) const {
  TP_THROW_UNLESS(index >= 0 && index < info_.num_frames, root_ << ": frame " << index
                                                                << " out of range (dataset has "
                                                                << info_.num_frames << ")");
  return timestamps_.at(info_.cameras.front())[index];
}

std::string DatasetReader::ImagePath(const std::string& camera, int64_t index) const {
  return JoinPath(JoinPath(JoinPath(root_, camera), "image"), FrameFileName(index, "png"));
}
std::string DatasetReader::DepthPath(const std::string& camera, int64_t index) const {
  return JoinPath(JoinPath(JoinPath(root_, camera), "depth"), FrameFileName(index, "pfm"));
}
std::string DatasetReader::MaskPath(const std::string& camera, int64_t index) const {
  return JoinPath(JoinPath(JoinPath(root_, camera), "mask"), FrameFileName(index, "png"));
}

// Three independent switches: nothing can be out of range (kept so that every options struct has
// a Check(); RecordedSourceOptions::Check calls it).
void DatasetReadOptions::Check() const {}

void DatasetReader::Read(int64_t index, const DatasetReadOptions& options, FrameSet* out) const {
  TP_CHECK(out != nullptr);
  TP_THROW_UNLESS(index >= 0 && index < info_.num_frames, root_ << ": frame " << index
                                                                << " out of range (dataset has "
                                                                << info_.num_frames << ")");
  FrameSet set;
  set.index = index;
  set.timestamp_s = timestamp(index);
  for (const std::string& cam : info_.cameras) {
    Frame f;
    f.camera = rig_.FindCamera(cam);
    f.camera_name = cam;
    f.frame_index = index;
    f.timestamp_s = timestamps_.at(cam)[index];
    const PinholeCamera& pc = rig_.camera(f.camera).camera;
    auto check_size = [&](const cv::Mat& m, const std::string& path, const char* what) {
      TP_THROW_UNLESS(m.cols == pc.width() && m.rows == pc.height(),
                      path << ": camera '" << cam << "', frame " << index << ": " << what << " is "
                           << SizeString(m) << ", expected " << pc.width() << "x" << pc.height());
    };
    auto read_png = [&](const std::string& path, int flags, const char* what) {
      TP_THROW_UNLESS(fs::exists(path), path << ": " << what << " file not found (camera '" << cam
                                             << "', frame " << index << ")");
      cv::Mat m;
      try {
        m = cv::imread(path, flags);
      } catch (const cv::Exception& e) {
        TP_THROW(path << ": cannot decode " << what << " (camera '" << cam << "', frame " << index
                      << "): " << e.err);
      }
      TP_THROW_UNLESS(!m.empty(), path << ": cannot decode " << what << " (camera '" << cam
                                       << "', frame " << index << ")");
      return m;
    };
    if (options.images) {
      const std::string path = ImagePath(cam, index);
      f.image = read_png(path, cv::IMREAD_COLOR, "image");
      check_size(f.image, path, "image");
    }
    if (options.depth && info_.has_depth) {
      const std::string path = DepthPath(cam, index);
      if (fs::exists(path)) {
        try {
          f.depth = ReadPfm(path);
        } catch (const InputError& e) {
          RethrowWithFrame(e, cam, index);
        }
        check_size(f.depth, path, "depth");
      }
    }
    if (options.masks && info_.has_masks) {
      const std::string path = MaskPath(cam, index);
      if (fs::exists(path)) {
        f.mask = read_png(path, cv::IMREAD_UNCHANGED, "mask");
        TP_THROW_UNLESS(f.mask.type() == CV_8UC1,
                        path << ": camera '" << cam << "', frame " << index << ": mask type is "
                             << TypeName(f.mask.type()) << ", expected 8-bit single channel");
        check_size(f.mask, path, "mask");
      }
    }
    set.frames.push_back(std::move(f));
  }
  *out = std::move(set);
}

PoseStream DatasetReader::ReadPoses(const std::string& stream_name) const {
  bool listed = false;
  std::string have;
  for (const std::string& s : info_.pose_streams) {
    listed = listed || s == stream_name;
    have += (have.empty() ? "" : ", ") + s;
  }
  TP_THROW_UNLESS(listed, JoinPath(root_, "dataset.yaml")
                              << ": pose_streams: no stream '" << stream_name
                              << "' (have: " << (have.empty() ? "none" : have) << ")");
  return ReadPoseStream(JoinPath(JoinPath(root_, "poses"), stream_name + ".txt"));
}

}  // namespace tp
