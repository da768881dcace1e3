#include "calib/rig.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <sstream>
#include <system_error>

#include "core/check.h"
#include "core/yaml.h"

namespace tp {

// ---------------------------------------------------------------------------------------------
// Rig

CameraId Rig::AddCamera(RigCamera camera) {
  TP_THROW_UNLESS(!camera.name.empty(), "rig '" << name_ << "': camera name is empty");
  TP_THROW_UNLESS(!TryFindCamera(camera.name).has_value(),
                  "rig '" << name_ << "': duplicate camera name '" << camera.name << "'");
  cameras_.push_back(std::move(camera));
  return CameraId{static_cast<int>(cameras_.size()) - 1};
}

void Rig::AddTriple(const std::string& name, const std::string& reference,
                    const std::string& partner0, const std::string& partner1) {
  const std::string context = "triple '" + name + "'";
  TP_THROW_UNLESS(!name.empty(), "rig '" << name_ << "': triple name is empty");
  for (const Triple& t : triples_) {
    TP_THROW_UNLESS(t.name != name, context << ": duplicate triple name");
  }
  Triple t;
  t.name = name;
  t.reference = FindCamera(reference, context);
  t.partners[0] = FindCamera(partner0, context);
  t.partners[1] = FindCamera(partner1, context);
  TP_THROW_UNLESS(t.reference != t.partners[0] && t.reference != t.partners[1] &&
                      t.partners[0] != t.partners[1],
                  context << ": cameras must be distinct, got reference '" << reference
                          << "', partners '" << partner0 << "', '" << partner1 << "'");
  triples_.push_back(std::move(t));
}

const RigCamera& Rig::camera(CameraId id) const {
  TP_CHECK(id.value >= 0 && id.value < num_cameras());
  return cameras_[id.value];
}

RigCamera& Rig::mutable_camera(CameraId id) {
  TP_CHECK(id.value >= 0 && id.value < num_cameras());
  return cameras_[id.value];
}

std::optional<CameraId> Rig::TryFindCamera(const std::string& name) const {
  for (int i = 0; i < num_cameras(); ++i) {
    if (cameras_[i].name == name) return CameraId{i};
  }
  return std::nullopt;
}

CameraId Rig::FindCamera(const std::string& name, const std::string& context) const {
  if (auto id = TryFindCamera(name)) return *id;
  std::ostringstream known;
  for (int i = 0; i < num_cameras(); ++i) known << (i ? ", " : "") << cameras_[i].name;
  TP_THROW((context.empty() ? "" : context + ": ")
           << "unknown camera '" << name << "' (rig '" << name_
           << "' has: " << (num_cameras() ? known.str() : "no cameras") << ")");
}

std::vector<CameraId> ParseCameraList(const Rig& rig, const std::string& list,
                                      const std::string& context) {
  std::vector<CameraId> ids;
  std::vector<std::string> entries;
  std::string entry;
  std::istringstream in(list);
  while (std::getline(in, entry, ',')) entries.push_back(entry);
  if (!list.empty() && list.back() == ',') entries.emplace_back();
  TP_THROW_UNLESS(!entries.empty(), context << ": empty camera list (give indices or names, e.g. "
                                            << "'0,3,6')");
  for (size_t k = 0; k < entries.size(); ++k) {
    const size_t b = entries[k].find_first_not_of(" \t"), e = entries[k].find_last_not_of(" \t");
    TP_THROW_UNLESS(b != std::string::npos,
                    context << ": entry " << k + 1 << " of '" << list << "' is empty");
    const std::string token = entries[k].substr(b, e - b + 1);
    CameraId id;
    if (token.find_first_not_of("0123456789") == std::string::npos) {
      int index = -1;
      const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), index);
      TP_THROW_UNLESS(ec == std::errc() && end == token.data() + token.size() && index >= 0 &&
                          index < rig.num_cameras(),
                      context << ": camera index " << token << " is out of range (rig '"
                              << rig.name() << "' has " << rig.num_cameras()
                              << " cameras, indices 0.." << rig.num_cameras() - 1 << ")");
      id = CameraId{index};
    } else {
      id = rig.FindCamera(token, context);
    }
    for (const CameraId& seen : ids)
      TP_THROW_UNLESS(seen != id, context << ": camera " << rig.camera(id).name << " (index "
                                          << id.value << ") is listed twice");
    ids.push_back(id);
  }
  return ids;
}

std::vector<std::pair<std::string, Eigen::Vector3d>> AlignmentCenters(
    const Rig& rig, const std::vector<CameraId>& cameras, const std::string& context) {
  TP_THROW_UNLESS(cameras.size() >= 3,
                  context << ": the alignment needs at least 3 cameras (a similarity has 7 degrees "
                             "of freedom), got "
                          << cameras.size());
  std::vector<std::pair<std::string, Eigen::Vector3d>> out;
  for (const CameraId& id : cameras) {
    TP_THROW_UNLESS(id.value >= 0 && id.value < rig.num_cameras(),
                    context << ": camera id " << id.value << " is not in rig '" << rig.name()
                            << "' (" << rig.num_cameras() << " cameras)");
    for (const auto& [name, center] : out)
      TP_THROW_UNLESS(name != rig.camera(id).name,
                      context << ": camera " << name << " is listed twice");
    out.emplace_back(rig.camera(id).name, rig.camera(id).center_in_world());
  }
  Eigen::Matrix3Xd D(3, out.size());
  for (size_t i = 0; i < out.size(); ++i) D.col(i) = out[i].second;
  const Eigen::Matrix3Xd Dc = D.colwise() - D.rowwise().mean();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(Dc);
  TP_THROW_UNLESS(svd.singularValues()(1) > 1e-6 * std::max(1.0, svd.singularValues()(0)),
                  context << ": the centres of the alignment cameras lie on one line; choose "
                             "cameras that span a plane");
  return out;
}

// ---------------------------------------------------------------------------------------------
// YAML helpers

namespace {

// Shortest decimal form that reads back to exactly the same double (std::to_chars: at most 17
// significant digits, locale-independent), always with a '.' or an exponent so that FileStorage
// parses it as a real rather than an int.
std::string FormatDouble(double v) {
  TP_CHECK(std::isfinite(v));
  char buf[64];
  const std::to_chars_result res = std::to_chars(buf, buf + sizeof(buf), v);
  TP_CHECK(res.ec == std::errc());
  std::string s(buf, res.ptr);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

std::string FormatList(const double* values, int n) {
  std::string s = "[";
  for (int i = 0; i < n; ++i) {
    if (i) s += ", ";
    s += FormatDouble(values[i]);
  }
  return s + "]";
}

template <typename Derived>
std::string FormatMatrixRowMajor(const Eigen::MatrixBase<Derived>& m) {
  std::vector<double> v;
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) v.push_back(m(r, c));
  return FormatList(v.data(), static_cast<int>(v.size()));
}

// A YAML scalar for a name: plain when unambiguous, otherwise double-quoted.
std::string FormatName(const std::string& s) {
  bool plain = !s.empty() && (std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_');
  for (char c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
      plain = false;
  }
  for (const char* reserved :
       {"true", "false", "True", "False", "yes", "no", "null", "Null", "NULL", "on", "off"}) {
    if (s == reserved) plain = false;
  }
  if (plain) return s;
  std::string q = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') q += '\\';
    q += c;
  }
  return q + "\"";
}

// Validates a 3x3 intrinsic matrix read from `field` and builds the camera.
PinholeCamera CameraFromK(const Eigen::MatrixXd& K, const YamlNode& field, int width, int height,
                          const Distortion& distortion, const std::string& camera_context) {
  TP_THROW_UNLESS(K.allFinite(), field.Location() << ": K has non-finite entries");
  TP_THROW_UNLESS(K(0, 1) == 0, field.Location() << ": K has nonzero skew K(0,1) = " << K(0, 1)
                                                 << "; the camera model has no skew");
  TP_THROW_UNLESS(K(1, 0) == 0 && K(2, 0) == 0 && K(2, 1) == 0 && K(2, 2) == 1,
                  field.Location()
                      << ": K must have the form [fx 0 cx; 0 fy cy; 0 0 1], got rows 2-3 ["
                      << K.row(1) << "; " << K.row(2) << "]");
  return PinholeCamera(width, height, K(0, 0), K(1, 1), K(0, 2), K(1, 2), distortion,
                       camera_context);
}

// Reads `distortion` as 4 (k3 = 0) or 5 OpenCV-order coefficients.
Distortion ReadDistortion(const YamlNode& node) {
  std::vector<double> d;
  if (node.node.isMap()) {  // opencv-matrix or ROS {rows, cols, data}
    const int rows = node.GetInt("rows");
    const int cols = node.GetInt("cols");
    TP_THROW_UNLESS((rows == 1 || cols == 1) && (rows * cols == 4 || rows * cols == 5),
                    node.Location()
                        << ": distortion must have 4 or 5 coefficients (k1 k2 p1 p2 [k3]), got a "
                        << rows << "x" << cols << " matrix");
    const Eigen::MatrixXd m = node.AsMatrix(rows, cols);
    for (int i = 0; i < m.size(); ++i) d.push_back(m(i));
  } else {
    d = node.AsDoubles();
  }
  TP_THROW_UNLESS(
      d.size() == 4 || d.size() == 5,
      node.Location() << ": distortion must have 4 or 5 coefficients (k1 k2 p1 p2 [k3]), got "
                      << d.size());
  std::array<double, 5> a{0, 0, 0, 0, 0};
  for (size_t i = 0; i < d.size(); ++i) a[i] = d[i];
  return Distortion::FromArray(a);
}

// world_from_cam as a flat list of 12 or 16 numbers, or a 3x4 / 4x4 matrix node.
Rigid3d ReadPose(const YamlNode& node) {
  int rows = 0;
  if (node.node.isMap()) {
    rows = node.GetInt("rows");
    const int cols = node.GetInt("cols");
    TP_THROW_UNLESS((rows == 3 || rows == 4) && cols == 4,
                    node.Location()
                        << ": expected a 3x4 [R|t] or 4x4 matrix, got " << rows << "x" << cols);
  } else {
    TP_THROW_UNLESS(node.IsSeq(), node.Location()
                                      << ": expected a list of 12 (3x4 [R|t]) or 16 (4x4) numbers");
    const int n = node.size();
    TP_THROW_UNLESS(n == 12 || n == 16, node.Location()
                                            << ": matrix has " << n
                                            << " values, expected 12 (3x4 [R|t]) or 16 (4x4)");
    rows = n / 4;
  }
  return RigidFromMatrix(node.AsMatrix(rows, 4), node.Location());
}

// Prefixes messages from Rig methods (which do not know the file) with `location`.
template <typename F>
void WithLocation(const std::string& location, F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    TP_THROW(location << ": " << e.what());
  }
}

Rig ParseRigDocument(const YamlReader& reader) {
  const YamlNode root = YamlNode::Root(reader);
  TP_THROW_UNLESS(root.node.isMap(),
                  reader.path() << ": expected a map with 'rig_name', 'cameras', 'triples'");
  Rig rig(root.GetString("rig_name", ""));
  const YamlNode cameras = root.Required("cameras");
  TP_THROW_UNLESS(cameras.IsSeq(), cameras.Location() << ": expected a list of cameras");
  for (int i = 0; i < cameras.size(); ++i) {
    const YamlNode c = cameras.At(i);
    RigCamera rc;
    rc.name = c.GetString("name");
    TP_THROW_UNLESS(!rc.name.empty(), c.Location() << ".name: camera name is empty");
    const std::string camera_context = c.Location() + " '" + rc.name + "'";
    const int width = c.GetInt("image_width");
    const int height = c.GetInt("image_height");
    TP_THROW_UNLESS(width > 0, camera_context << ": image_width must be positive, got " << width);
    TP_THROW_UNLESS(height > 0,
                    camera_context << ": image_height must be positive, got " << height);
    const YamlNode k_node = c.Required("K");
    const Eigen::MatrixXd K = k_node.AsMatrix(3, 3);
    const Distortion distortion =
        c.Has("distortion") ? ReadDistortion(c["distortion"]) : Distortion{};
    rc.camera = CameraFromK(K, k_node, width, height, distortion, camera_context);
    rc.world_from_cam = ReadPose(c.Required("world_from_cam"));
    WithLocation(c.Location(), [&] { rig.AddCamera(std::move(rc)); });
  }
  if (root.Has("triples")) {
    const YamlNode triples = root["triples"];
    TP_THROW_UNLESS(triples.IsSeq(), triples.Location() << ": expected a list of triples");
    for (int i = 0; i < triples.size(); ++i) {
      const YamlNode t = triples.At(i);
      const std::string name = t.GetString("name");
      const std::string reference = t.GetString("reference");
      const YamlNode partners = t.Required("partners");
      TP_THROW_UNLESS(partners.IsSeq() && partners.size() == 2,
                      partners.Location()
                          << ": expected a list of exactly 2 partner camera names, got "
                          << (partners.IsSeq() ? std::to_string(partners.size()) + " entries"
                                               : std::string("a non-list")));
      const std::vector<std::string> p = partners.AsStrings();
      WithLocation(t.Location(), [&] { rig.AddTriple(name, reference, p[0], p[1]); });
    }
  }
  return rig;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Rig YAML

Rig ReadRig(const std::string& path) { return ParseRigDocument(YamlReader(path)); }

Rig ParseRig(const std::string& yaml_text, const std::string& name_for_messages) {
  return ParseRigDocument(YamlReader::FromString(yaml_text, name_for_messages));
}

std::string RigToYaml(const Rig& rig) {
  std::ostringstream out;
  out << "rig_name: " << FormatName(rig.name()) << "\n";
  if (rig.cameras().empty()) {
    out << "cameras: []\n";
  } else {
    out << "cameras:\n";
    for (const RigCamera& rc : rig.cameras()) {
      const PinholeCamera& cam = rc.camera;
      const std::array<double, 5> d = cam.distortion().ToArray();
      out << "  - name: " << FormatName(rc.name) << "\n"
          << "    image_width: " << cam.width() << "\n"
          << "    image_height: " << cam.height() << "\n"
          << "    K: " << FormatMatrixRowMajor(cam.K()) << "\n"
          << "    distortion: " << FormatList(d.data(), 5) << "\n"
          << "    world_from_cam: " << FormatMatrixRowMajor(rc.world_from_cam.ToMatrix3x4())
          << "\n";
    }
  }
  if (rig.triples().empty()) {
    out << "triples: []\n";
  } else {
    out << "triples:\n";
    for (const Triple& t : rig.triples()) {
      out << "  - name: " << FormatName(t.name) << "\n"
          << "    reference: " << FormatName(rig.camera(t.reference).name) << "\n"
          << "    partners: [" << FormatName(rig.camera(t.partners[0]).name) << ", "
          << FormatName(rig.camera(t.partners[1]).name) << "]\n";
    }
  }
  return out.str();
}

void WriteRig(const Rig& rig, const std::string& path) { WriteTextFile(path, RigToYaml(rig)); }

// ---------------------------------------------------------------------------------------------
// ROS camera_info

std::string CameraInfoToYaml(const std::string& camera_name, const PinholeCamera& camera) {
  const std::array<double, 5> d = camera.distortion().ToArray();
  Eigen::Matrix<double, 3, 4> P = Eigen::Matrix<double, 3, 4>::Zero();
  P.leftCols<3>() = camera.K();
  std::ostringstream out;
  // No "%YAML" directive: ROS's yaml-cpp rejects OpenCV's "%YAML:1.0".
  out << "image_width: " << camera.width() << "\n"
      << "image_height: " << camera.height() << "\n"
      << "camera_name: " << FormatName(camera_name) << "\n"
      << "camera_matrix:\n"
      << "  rows: 3\n"
      << "  cols: 3\n"
      << "  data: " << FormatMatrixRowMajor(camera.K()) << "\n"
      << "distortion_model: plumb_bob\n"
      << "distortion_coefficients:\n"
      << "  rows: 1\n"
      << "  cols: 5\n"
      << "  data: " << FormatList(d.data(), 5) << "\n"
      << "rectification_matrix:\n"
      << "  rows: 3\n"
      << "  cols: 3\n"
      << "  data: " << FormatMatrixRowMajor(Eigen::Matrix3d::Identity()) << "\n"
      << "projection_matrix:\n"
      << "  rows: 3\n"
      << "  cols: 4\n"
      << "  data: " << FormatMatrixRowMajor(P) << "\n";
  return out.str();
}

void WriteCameraInfo(const std::string& camera_name, const PinholeCamera& camera,
                     const std::string& path) {
  WriteTextFile(path, CameraInfoToYaml(camera_name, camera));
}

PinholeCamera ReadCameraInfo(const std::string& path, std::string* name) {
  return ParseCameraInfo(ReadTextFile(path), path, name);
}

PinholeCamera ParseCameraInfo(const std::string& yaml_text, const std::string& path,
                              std::string* name) {
  const YamlReader reader = YamlReader::FromString(yaml_text, path);
  const YamlNode root = YamlNode::Root(reader);
  TP_THROW_UNLESS(root.node.isMap(), path << ": expected a ROS camera_info map");
  const std::string camera_name = root.GetString("camera_name", "");
  const std::string camera_context =
      path + (camera_name.empty() ? "" : " (camera '" + camera_name + "')");
  const int width = root.GetInt("image_width");
  const int height = root.GetInt("image_height");
  TP_THROW_UNLESS(width > 0, camera_context << ": image_width must be positive, got " << width);
  TP_THROW_UNLESS(height > 0, camera_context << ": image_height must be positive, got " << height);
  const YamlNode model = root.Required("distortion_model");
  const std::string model_name = model.AsString();
  TP_THROW_UNLESS(model_name == "plumb_bob", model.Location()
                                                 << ": unsupported distortion_model '" << model_name
                                                 << "'; only plumb_bob is supported");
  const YamlNode k_node = root.Required("camera_matrix");
  const Eigen::MatrixXd K = k_node.AsMatrix(3, 3);
  const Distortion distortion = ReadDistortion(root.Required("distortion_coefficients"));
  // rectification_matrix and projection_matrix describe the rectified image and are not part of the
  // raw camera model; they are ignored.
  PinholeCamera camera = CameraFromK(K, k_node, width, height, distortion, camera_context);
  if (name != nullptr) *name = camera_name;
  return camera;
}

}  // namespace tp
