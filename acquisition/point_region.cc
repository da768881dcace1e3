#include "acquisition/point_region.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/check.h"

namespace tp::acq {

int64_t WallClockNs() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

void PointRegion::UpdateBox() {
  if (points.empty()) {
    box_min.setZero();
    box_max.setZero();
    return;
  }
  box_min = box_max = points.front();
  for (const Eigen::Vector3f& p : points) {
    box_min = box_min.cwiseMin(p);
    box_max = box_max.cwiseMax(p);
  }
}

void WritePly(const std::string& path, const std::vector<Eigen::Vector3f>& points,
              const std::vector<Rgb8>& colors) {
  TP_THROW_UNLESS(colors.empty() || colors.size() == points.size(),
                  path << ": " << points.size() << " points but " << colors.size() << " colours");
  const bool rgb = !colors.empty();
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    TP_THROW_UNLESS(out.good(), path << ": cannot open for writing");
    out << "ply\nformat binary_little_endian 1.0\ncomment telepresence point region\n"
        << "element vertex " << points.size() << "\n"
        << "property float x\nproperty float y\nproperty float z\n";
    if (rgb) out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    out << "end_header\n";
    std::vector<char> buf;
    const size_t stride = rgb ? 15 : 12;
    buf.resize(points.size() * stride);
    for (size_t i = 0; i < points.size(); ++i) {
      std::memcpy(&buf[i * stride], points[i].data(), 12);
      if (rgb) std::memcpy(&buf[i * stride + 12], colors[i].data(), 3);
    }
    out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
    TP_THROW_UNLESS(out.good(), path << ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  TP_THROW_UNLESS(!ec, path << ": cannot rename from " << tmp << ": " << ec.message());
}

void WritePly(const std::string& path, const PointRegion& region) {
  WritePly(path, region.points, region.colors);
}

namespace {

enum class PlyType { kChar, kUChar, kShort, kUShort, kInt, kUInt, kFloat, kDouble };

bool ParsePlyType(const std::string& s, PlyType* t, int* size) {
  struct Entry {
    const char* a;
    const char* b;
    PlyType t;
    int size;
  };
  static const Entry kTypes[] = {
      {"char", "int8", PlyType::kChar, 1},      {"uchar", "uint8", PlyType::kUChar, 1},
      {"short", "int16", PlyType::kShort, 2},   {"ushort", "uint16", PlyType::kUShort, 2},
      {"int", "int32", PlyType::kInt, 4},       {"uint", "uint32", PlyType::kUInt, 4},
      {"float", "float32", PlyType::kFloat, 4}, {"double", "float64", PlyType::kDouble, 8}};
  for (const Entry& e : kTypes)
    if (s == e.a || s == e.b) {
      *t = e.t;
      *size = e.size;
      return true;
    }
  return false;
}

double ReadBinary(const char* p, PlyType t) {
  switch (t) {
    case PlyType::kChar:
      return static_cast<int8_t>(*p);
    case PlyType::kUChar:
      return static_cast<uint8_t>(*p);
    case PlyType::kShort: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case PlyType::kUShort: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case PlyType::kInt: {
      int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case PlyType::kUInt: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case PlyType::kFloat: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case PlyType::kDouble: {
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
  }
  return 0;
}

}  // namespace

namespace {

void ReadPlyStream(std::istream& in, const std::string& path, std::vector<Eigen::Vector3f>* points,
                   std::vector<Rgb8>* colors) {
  std::string line;
  std::getline(in, line);
  TP_THROW_UNLESS(line == "ply" || line == "ply\r", path << ": line 1: not a PLY file");
  bool binary = false;
  int64_t num_vertices = -1;
  bool in_vertex = false, vertex_seen = false;
  struct Prop {
    std::string name;
    PlyType type;
    int size;
    int offset;
  };
  std::vector<Prop> props;
  int stride = 0;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string kw;
    ls >> kw;
    if (kw == "format") {
      std::string f;
      ls >> f;
      TP_THROW_UNLESS(f == "ascii" || f == "binary_little_endian",
                      path << ": line " << line_no << ": unsupported format '" << f << "'");
      binary = f != "ascii";
    } else if (kw == "element") {
      std::string name;
      int64_t n = -1;
      ls >> name >> n;
      TP_THROW_UNLESS(!ls.fail() && n >= 0, path << ": line " << line_no << ": bad element line");
      TP_THROW_UNLESS(!vertex_seen || name != "vertex",
                      path << ": line " << line_no << ": second vertex element");
      TP_THROW_UNLESS(name == "vertex" || vertex_seen,
                      path << ": line " << line_no << ": element '" << name
                           << "' before the vertices is not supported");
      in_vertex = name == "vertex";
      if (in_vertex) {
        vertex_seen = true;
        num_vertices = n;
      }
    } else if (kw == "property" && in_vertex) {
      std::string type, name;
      ls >> type >> name;
      TP_THROW_UNLESS(type != "list",
                      path << ": line " << line_no << ": list property in vertex element");
      Prop p;
      p.name = name;
      TP_THROW_UNLESS(ParsePlyType(type, &p.type, &p.size),
                      path << ": line " << line_no << ": unknown property type '" << type << "'");
      p.offset = stride;
      stride += p.size;
      props.push_back(p);
    } else if (kw == "end_header") {
      break;
    }
  }
  TP_THROW_UNLESS(num_vertices >= 0, path << ": no vertex element in the header");
  int ix = -1, iy = -1, iz = -1, ir = -1, ig = -1, ib = -1;
  for (int i = 0; i < static_cast<int>(props.size()); ++i) {
    const std::string& n = props[i].name;
    if (n == "x") ix = i;
    if (n == "y") iy = i;
    if (n == "z") iz = i;
    if (n == "red" || n == "r") ir = i;
    if (n == "green" || n == "g") ig = i;
    if (n == "blue" || n == "b") ib = i;
  }
  TP_THROW_UNLESS(ix >= 0 && iy >= 0 && iz >= 0, path << ": vertex element lacks x, y or z");
  const bool rgb = ir >= 0 && ig >= 0 && ib >= 0;
  points->clear();
  // The header's count is not trusted for the allocation (a count of 1e11 asked for 1.2 TB): at
  // most kPlyReserveVertices up front; a file shorter than its count fails at its first missing
  // vertex.
  constexpr int64_t kPlyReserveVertices = int64_t{1} << 20;
  points->reserve(static_cast<size_t>(std::min(num_vertices, kPlyReserveVertices)));
  if (colors) colors->clear();
  std::vector<char> rec(stride);
  std::vector<double> vals(props.size());
  for (int64_t v = 0; v < num_vertices; ++v) {
    if (binary) {
      in.read(rec.data(), stride);
      TP_THROW_UNLESS(in.gcount() == stride,
                      path << ": truncated at vertex " << v << " of " << num_vertices);
      for (size_t i = 0; i < props.size(); ++i)
        vals[i] = ReadBinary(&rec[props[i].offset], props[i].type);
    } else {
      for (size_t i = 0; i < props.size(); ++i) {
        in >> vals[i];
        TP_THROW_UNLESS(!in.fail(), path << ": vertex " << v << ": cannot parse property '"
                                         << props[i].name << "'");
      }
    }
    points->emplace_back(vals[ix], vals[iy], vals[iz]);
    if (rgb) {
      for (const int c : {ir, ig, ib}) {
        TP_THROW_UNLESS(vals[c] >= 0 && vals[c] <= 255, path << ": vertex " << v << ": colour '"
                                                             << props[c].name << "' is " << vals[c]
                                                             << ", outside 0..255");
      }
    }
    if (colors && rgb)
      colors->push_back({static_cast<uint8_t>(vals[ir]), static_cast<uint8_t>(vals[ig]),
                         static_cast<uint8_t>(vals[ib])});
  }
}

}  // namespace

void ReadPly(const std::string& path, std::vector<Eigen::Vector3f>* points,
             std::vector<Rgb8>* colors) {
  std::ifstream in(path, std::ios::binary);
  TP_THROW_UNLESS(in.good(), path << ": cannot open");
  ReadPlyStream(in, path, points, colors);
}

void ParsePly(const std::string& data, const std::string& name,
              std::vector<Eigen::Vector3f>* points, std::vector<Rgb8>* colors) {
  std::istringstream in(data, std::ios::binary);
  ReadPlyStream(in, name, points, colors);
}

PlyRegionSink::PlyRegionSink(std::string dir, int every_nth_frame)
    : dir_(std::move(dir)), every_nth_(every_nth_frame) {
  TP_THROW_UNLESS(every_nth_ >= 1,
                  "PlyRegionSink: every_nth_frame must be >= 1, got " << every_nth_);
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  TP_THROW_UNLESS(!ec, dir_ << ": cannot create directory: " << ec.message());
}

void PlyRegionSink::PublishBackground(const PointRegion& background) {
  WritePly(dir_ + "/background_" + background.source + ".ply", background);
  ++files_written_;
}

void PlyRegionSink::PublishRegions(const RegionFrame& frame) {
  if (frame.frame_index % every_nth_ != 0) return;
  for (const PointRegion& r : frame.regions) {
    char name[96];
    std::snprintf(name, sizeof(name), "_f%06lld_r%u.ply", static_cast<long long>(frame.frame_index),
                  r.region_id);
    WritePly(dir_ + "/" + frame.source + name, r);
    ++files_written_;
  }
}

int64_t PlyRegionSink::files_written() const { return files_written_.load(); }

}  // namespace tp::acq
