#include "datasets/synthetic/scene.h"

#include <cmath>
#include <filesystem>
#include <set>

#include "core/check.h"
#include "core/yaml.h"
#include "datasets/synthetic/mesh_file.h"

namespace tp {
namespace {

Eigen::Vector3d Vec3(const YamlNode& node) {
  const Eigen::MatrixXd m = node.AsMatrix(1, 3);
  return Eigen::Vector3d(m(0, 0), m(0, 1), m(0, 2));
}

Eigen::Vector3d PositiveSize(const YamlNode& node) {
  Eigen::Vector3d s = Vec3(node);
  TP_THROW_UNLESS(s.minCoeff() > 0, node.Location() << ": sizes must be positive");
  return s;
}

// A box spanning [lo, hi] (object frame).
Mesh BoxSpan(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  Mesh m = MakeBox(hi - lo);
  const Eigen::Vector3d c = 0.5 * (lo + hi);
  for (auto& v : m.vertices) v += c.cast<float>();
  for (auto& uv : m.uv)
    uv += Eigen::Vector2f(static_cast<float>(c.x() + c.z()), static_cast<float>(c.y() + c.z()));
  return m;
}

Mesh MakeDock(const YamlNode& n) {
  const Eigen::Vector3d outer = PositiveSize(n.Required("outer"));  // width x, depth y, height z
  const Eigen::MatrixXd slot = n.Required("slot").AsMatrix(1, 2);   // width, height of the opening
  const double wall = n.GetDouble("wall", 0.01);
  const double W = outer.x(), D = outer.y(), H = outer.z(), sw = slot(0, 0), sh = slot(0, 1);
  TP_THROW_UNLESS(wall > 0 && sw > 0 && sh > 0 && sw < W && sh + wall < H && wall < D,
                  n.Location() << ": slot " << sw << "x" << sh << " with wall " << wall
                               << " does not fit in the outer box " << W << "x" << D << "x" << H);
  const double z0 = wall, z1 = wall + sh, y0 = -D / 2, y1 = D / 2;
  Mesh m;
  m.Append(BoxSpan({-W / 2, y0, 0}, {W / 2, y1, z0}));            // base
  m.Append(BoxSpan({-W / 2, y0, z1}, {W / 2, y1, H}));            // top
  m.Append(BoxSpan({-W / 2, y0, z0}, {-sw / 2, y1, z1}));         // left block
  m.Append(BoxSpan({sw / 2, y0, z0}, {W / 2, y1, z1}));           // right block
  m.Append(BoxSpan({-sw / 2, y1 - wall, z0}, {sw / 2, y1, z1}));  // back wall
  return m;
}

// `shape: mesh`: a PLY or OBJ file, a relative path taken from the scene file's folder, scaled,
// with box-projected texture coordinates (mesh_file.h). Errors name the scene field and the file.
Mesh MakeFileMesh(const YamlNode& n, const std::string& scene_file) {
  const std::string file = n.GetString("file");
  std::filesystem::path path(file);
  if (path.is_relative()) path = std::filesystem::path(scene_file).parent_path() / path;
  MeshFileOptions o;
  o.scale = n.GetDouble("scale", 1.0);
  TP_THROW_UNLESS(std::isfinite(o.scale) && o.scale > 0,
                  n["scale"].Location() << ": must be positive, got " << o.scale);
  try {
    return BoxProjectUv(ReadMeshFile(path.string(), o));
  } catch (const InputError& e) {
    TP_THROW(n["file"].Location() << ": " << e.what());
  }
}

Mesh MakeShape(const YamlNode& n, const std::string& scene_file) {
  const std::string shape = n.GetString("shape");
  if (shape == "box") return MakeBox(PositiveSize(n.Required("size")));
  if (shape == "quad") {
    const Eigen::MatrixXd s = n.Required("size").AsMatrix(1, 2);
    TP_THROW_UNLESS(s(0, 0) > 0 && s(0, 1) > 0, n["size"].Location() << ": sizes must be positive");
    return MakeQuad(s(0, 0), s(0, 1));
  }
  if (shape == "cylinder") {
    const double r = n.GetDouble("radius"), l = n.GetDouble("length");
    TP_THROW_UNLESS(r > 0 && l > 0, n.Location() << ": radius and length must be positive");
    return MakeCylinder(r, l, n.GetInt("segments", 24));
  }
  if (shape == "dock") return MakeDock(n);
  if (shape == "mesh") return MakeFileMesh(n, scene_file);
  TP_THROW(n["shape"].Location() << ": unknown shape '" << shape
                                 << "' (box, quad, cylinder, dock, mesh)");
}

Eigen::Vector3f NamedColor(const std::string& name, const YamlNode& where) {
  if (name == "green") return {0.10f, 0.80f, 0.15f};
  if (name == "red") return {0.85f, 0.08f, 0.08f};
  if (name == "blue") return {0.10f, 0.20f, 0.85f};
  if (name == "yellow") return {0.90f, 0.85f, 0.10f};
  TP_THROW(where.Location() << ": unknown marker colour '" << name
                            << "' (green, red, blue, yellow)");
}

}  // namespace

void Mesh::Append(const Mesh& other, const Rigid3d& this_from_other,
                  const Eigen::Vector2f& uv_offset) {
  const int base = static_cast<int>(vertices.size());
  const Eigen::Matrix3f R = this_from_other.RotationMatrix().cast<float>();
  const Eigen::Vector3f t = this_from_other.translation.cast<float>();
  for (const auto& v : other.vertices) vertices.push_back(R * v + t);
  for (const auto& u : other.uv) uv.push_back(u + uv_offset);
  for (const auto& tri : other.triangles)
    triangles.push_back(tri + Eigen::Vector3i::Constant(base));
}

Mesh MakeQuad(double size_x, double size_y) {
  Mesh m;
  const float hx = static_cast<float>(size_x / 2), hy = static_cast<float>(size_y / 2);
  m.vertices = {{-hx, -hy, 0}, {hx, -hy, 0}, {hx, hy, 0}, {-hx, hy, 0}};
  m.uv = {{-hx, -hy}, {hx, -hy}, {hx, hy}, {-hx, hy}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

Mesh MakeBox(const Eigen::Vector3d& size) {
  Mesh m;
  const Eigen::Vector3d h = size / 2;
  // Each face: a quad in its own frame, normal along +z, placed by a rotation and offset.
  struct Face {
    Eigen::Matrix3d R;
    double w, l, d;
  };
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  auto rot = [](double angle, const Eigen::Vector3d& axis) {
    return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  };
  const Face faces[6] = {
      {I, size.x(), size.y(), h.z()},                                    // +z
      {rot(M_PI, Eigen::Vector3d::UnitX()), size.x(), size.y(), h.z()},  // -z
      {rot(M_PI / 2, Eigen::Vector3d::UnitY()) * rot(M_PI / 2, Eigen::Vector3d::UnitZ()), size.y(),
       size.z(), h.x()},  // +x
      {rot(-M_PI / 2, Eigen::Vector3d::UnitY()) * rot(-M_PI / 2, Eigen::Vector3d::UnitZ()),
       size.y(), size.z(), h.x()},                                            // -x
      {rot(-M_PI / 2, Eigen::Vector3d::UnitX()), size.x(), size.z(), h.y()},  // +y
      {rot(M_PI / 2, Eigen::Vector3d::UnitX()), size.x(), size.z(), h.y()},   // -y
  };
  for (int f = 0; f < 6; ++f) {
    const Face& face = faces[f];
    const Mesh quad = MakeQuad(face.w, face.l);
    Rigid3d pose(face.R, face.R * Eigen::Vector3d(0, 0, face.d));
    m.Append(quad, pose,
             Eigen::Vector2f(0.37f * static_cast<float>(f), 0.61f * static_cast<float>(f)));
  }
  return m;
}

Mesh MakeCylinder(double radius, double length, int segments) {
  TP_THROW_UNLESS(segments >= 3, "cylinder: segments must be >= 3, got " << segments);
  Mesh m;
  const float r = static_cast<float>(radius), hl = static_cast<float>(length / 2);
  for (int i = 0; i <= segments; ++i) {
    const float a = static_cast<float>(2 * M_PI * i / segments);
    const float x = r * std::cos(a), y = r * std::sin(a);
    m.vertices.push_back({x, y, -hl});
    m.vertices.push_back({x, y, hl});
    m.uv.push_back({a * r, -hl});
    m.uv.push_back({a * r, hl});
  }
  for (int i = 0; i < segments; ++i) {
    const int a = 2 * i, b = 2 * i + 1, c = 2 * i + 2, d = 2 * i + 3;
    m.triangles.push_back({a, c, d});
    m.triangles.push_back({a, d, b});
  }
  for (int cap = 0; cap < 2; ++cap) {
    const float z = cap ? hl : -hl;
    const int center = static_cast<int>(m.vertices.size());
    m.vertices.push_back({0, 0, z});
    m.uv.push_back({0, 0});
    for (int i = 0; i < segments; ++i) {
      const int a = 2 * i + cap, b = 2 * (i + 1) + cap;
      if (cap)
        m.triangles.push_back({center, a, b});
      else
        m.triangles.push_back({center, b, a});
    }
  }
  return m;
}

std::pair<std::string, std::string> SplitTransformName(const std::string& name) {
  const auto pos = name.find("_from_");
  TP_THROW_UNLESS(pos != std::string::npos && pos > 0 && pos + 6 < name.size(),
                  "pose stream '" << name << "': expected a name of the form a_from_b");
  return {name.substr(0, pos), name.substr(pos + 6)};
}

const SceneFrame& Scene::frame(const std::string& name) const {
  const auto it = frame_index_.find(name);
  TP_THROW_UNLESS(it != frame_index_.end(), file << ": unknown frame '" << name << "'");
  return frames[it->second];
}

Rigid3d Scene::WorldFrom(const std::string& name, double t) const {
  const SceneFrame& f = frame(name);
  if (f.parent.empty()) return Rigid3d();
  const Rigid3d world_from_parent = WorldFrom(f.parent, t);
  if (f.motion.type == Motion::Type::kLookAt) {
    const Rigid3d world_from_target = WorldFrom(f.motion.look_at_frame, t);
    const Eigen::Vector3d target_in_parent =
        world_from_parent.Inverse() * (world_from_target * f.motion.TargetOffset(t));
    return world_from_parent * f.motion.Evaluate(t, target_in_parent);
  }
  return world_from_parent * f.motion.Evaluate(t);
}

Rigid3d Scene::Transform(const std::string& a, const std::string& b, double t) const {
  return WorldFrom(a, t).Inverse() * WorldFrom(b, t);
}

Rigid3d Scene::StreamPose(const std::string& stream, double t) const {
  const auto [a, b] = SplitTransformName(stream);
  return Transform(a, b, t);
}

bool Scene::IsDynamic(const std::string& name) const {
  const SceneFrame& f = frame(name);
  if (f.motion.type != Motion::Type::kStatic) return true;
  return !f.parent.empty() && IsDynamic(f.parent);
}

SceneFrame& Scene::mutable_frame(const std::string& name) {
  const auto it = frame_index_.find(name);
  TP_THROW_UNLESS(it != frame_index_.end(), file << ": unknown frame '" << name << "'");
  return frames[it->second];
}

Scene Scene::Empty(const std::string& name) {
  Scene s;
  s.name = name;
  s.file = "(scene '" + name + "' built in code)";
  s.frames.push_back({"world", "", Motion()});
  s.frame_index_["world"] = 0;
  return s;
}

void Scene::AddFrame(const std::string& name, const std::string& parent, const Motion& motion) {
  TP_THROW_UNLESS(!frame_index_.count(name), file << ": frame '" << name << "' defined twice");
  TP_THROW_UNLESS(frame_index_.count(parent),
                  file << ": frame '" << name << "' has unknown parent '" << parent << "'");
  frame_index_[name] = static_cast<int>(frames.size());
  frames.push_back({name, parent, motion});
}

const SceneCamera& Scene::camera(const std::string& name) const {
  for (const auto& c : cameras)
    if (c.name == name) return c;
  TP_THROW(file << ": unknown camera '" << name << "'");
}

Rig Scene::MakeRig(double t) const {
  Rig rig(name);
  for (const SceneCamera& c : cameras) rig.AddCamera({c.name, c.camera, WorldFrom(c.name, t)});
  for (const auto& tr : triples) rig.AddTriple(tr[0], tr[1], tr[2], tr[3]);
  return rig;
}

Scene LoadScene(const std::string& path) { return ParseScene(ReadTextFile(path), path); }

Scene ParseScene(const std::string& yaml_text, const std::string& file) {
  const YamlReader reader = YamlReader::FromString(yaml_text, file);
  const YamlNode root = YamlNode::Root(reader);
  Scene s;
  s.file = file;
  s.name = root.GetString("name");
  s.fps = root.GetDouble("fps");
  TP_THROW_UNLESS(s.fps > 0, file << ": field 'fps' must be positive, got " << s.fps);
  s.num_frames = root.GetInt("num_frames");
  TP_THROW_UNLESS(s.num_frames > 0, file << ": field 'num_frames' must be positive");
  s.seed = static_cast<uint32_t>(root.GetInt("seed", 1));
  if (root.Has("light")) {
    const YamlNode l = root["light"];
    if (l.Has("direction")) {
      const Eigen::Vector3d d = Vec3(l["direction"]);
      TP_THROW_UNLESS(d.norm() > 0, l["direction"].Location() << ": must be non-zero");
      s.light.direction_to_light = d.normalized();
    }
    s.light.ambient = static_cast<float>(l.GetDouble("ambient", s.light.ambient));
    s.light.diffuse = static_cast<float>(l.GetDouble("diffuse", s.light.diffuse));
    s.light.shadows = l.GetBool("shadows", s.light.shadows);
  }
  if (root.Has("noise")) {
    s.noise.sigma = root["noise"].GetDouble("sigma", 0);
    s.noise.blur_sigma = root["noise"].GetDouble("blur_sigma", 0);
    TP_THROW_UNLESS(s.noise.sigma >= 0 && s.noise.blur_sigma >= 0,
                    root["noise"].Location() << ": sigma and blur_sigma must be >= 0");
  }
  if (root.Has("background")) s.background = Vec3(root["background"]).cast<float>();

  s.frames.push_back({"world", "", Motion()});
  s.frame_index_["world"] = 0;
  auto add_frame = [&](const std::string& name, const std::string& parent, Motion motion,
                       const YamlNode& where) {
    TP_THROW_UNLESS(!s.frame_index_.count(name), where.Location()
                                                     << ": frame '" << name << "' defined twice");
    s.frame_index_[name] = static_cast<int>(s.frames.size());
    s.frames.push_back({name, parent, std::move(motion)});
  };
  const YamlNode frames = root["frames"];
  for (int i = 0; i < frames.size(); ++i) {
    const YamlNode f = frames.At(i);
    const Rigid3d base = ParsePose(f["pose"]);
    add_frame(f.GetString("name"), f.GetString("parent", "world"), ParseMotion(f["motion"], base),
              f);
  }

  const YamlNode cams = root["cameras"];
  for (int i = 0; i < cams.size(); ++i) {
    const YamlNode c = cams.At(i);
    SceneCamera cam;
    cam.name = c.GetString("name");
    Distortion d;
    if (c.Has("distortion")) {
      const std::vector<double> k = c["distortion"].AsDoubles();
      TP_THROW_UNLESS(k.size() == 5, c["distortion"].Location()
                                         << ": expected 5 coefficients k1 k2 p1 p2 k3");
      d = Distortion::FromArray({k[0], k[1], k[2], k[3], k[4]});
    }
    const int w = c.GetInt("width"), h = c.GetInt("height");
    cam.camera =
        PinholeCamera(w, h, c.GetDouble("fx"), c.GetDouble("fy"), c.GetDouble("cx", (w - 1) / 2.0),
                      c.GetDouble("cy", (h - 1) / 2.0), d, file + ": camera '" + cam.name + "'");
    cam.antialias = c.GetInt("antialias", 1);
    TP_THROW_UNLESS(cam.antialias >= 1 && cam.antialias <= 8, c["antialias"].Location()
                                                                  << ": must be in 1..8");
    Rigid3d base;
    if (c.Has("pose")) {
      const YamlNode p = c["pose"];
      if (p.Has("eye")) {
        base = LookAt(Vec3(p["eye"]), Vec3(p.Required("target")),
                      p.Has("up") ? Vec3(p["up"]) : Eigen::Vector3d(0, 0, 1));
      } else {
        base = ParsePose(p);
      }
    }
    add_frame(cam.name, c.GetString("parent", "world"), ParseMotion(c["motion"], base), c);
    s.cameras.push_back(cam);
  }

  std::set<int> ids;
  const YamlNode objs = root["objects"];
  for (int i = 0; i < objs.size(); ++i) {
    const YamlNode o = objs.At(i);
    SceneObject obj;
    obj.name = o.GetString("name");
    obj.id = o.GetInt("id");
    TP_THROW_UNLESS(obj.id >= 1 && obj.id <= 255, o["id"].Location() << ": must be in 1..255");
    TP_THROW_UNLESS(ids.insert(obj.id).second, o["id"].Location()
                                                   << ": id " << obj.id << " used twice");
    obj.frame = o.GetString("frame", "world");
    Mesh local = MakeShape(o, file);
    obj.mesh.Append(local, ParsePose(o["pose"]));
    obj.texture = ParseTexture(o["texture"]);
    s.objects.push_back(std::move(obj));
  }

  const YamlNode marks = root["markers"];
  for (int i = 0; i < marks.size(); ++i) {
    const YamlNode mk = marks.At(i);
    Marker m;
    m.name = mk.GetString("name");
    m.frame = mk.GetString("frame", "world");
    m.color = mk.GetString("color");
    m.center = Vec3(mk.Required("center"));
    m.normal = mk.Has("normal") ? Vec3(mk["normal"]).normalized() : Eigen::Vector3d::UnitZ();
    m.size = mk.GetDouble("size");
    TP_THROW_UNLESS(m.size > 0, mk["size"].Location() << ": must be positive");
    m.object_id = mk.GetInt("id");
    TP_THROW_UNLESS(m.object_id >= 1 && m.object_id <= 255, mk["id"].Location()
                                                                << ": must be in 1..255");
    TP_THROW_UNLESS(ids.insert(m.object_id).second, mk["id"].Location()
                                                        << ": id " << m.object_id << " used twice");
    // A quad facing `normal`, lifted 0.5 mm off the surface it sits on (a paper sticker's
    // thickness) so it never z-fights; `center` is then the centre of the quad as rendered.
    m.center += 0.0005 * m.normal;
    const Eigen::Quaterniond q =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), m.normal);
    SceneObject obj;
    obj.name = m.name;
    obj.id = m.object_id;
    obj.frame = m.frame;
    obj.is_marker = true;
    obj.mesh.Append(MakeQuad(m.size, m.size), Rigid3d(q, m.center));
    obj.texture.type = TextureType::kSolid;
    obj.texture.color = NamedColor(m.color, mk["color"]);
    s.objects.push_back(std::move(obj));
    s.markers.push_back(m);
  }

  const YamlNode triples = root["triples"];
  for (int i = 0; i < triples.size(); ++i) {
    const YamlNode t = triples.At(i);
    const std::vector<std::string> partners = t.Required("partners").AsStrings();
    TP_THROW_UNLESS(partners.size() == 2, t["partners"].Location()
                                              << ": expected two camera names");
    s.triples.push_back({t.GetString("name"), t.GetString("reference"), partners[0], partners[1]});
  }
  if (root.Has("pose_streams")) s.pose_streams = root["pose_streams"].AsStrings();
  if (root.Has("depth_cameras") || !root["depth_cameras"].node.empty()) {
    const YamlNode dc = root["depth_cameras"];
    TP_THROW_UNLESS(dc.IsSeq(), dc.Location() << ": expected a list of camera names");
    s.depth_cameras = dc.size() ? dc.AsStrings() : std::vector<std::string>();
    for (const std::string& c : s.depth_cameras) s.camera(c);  // throws naming an unknown camera
  } else {
    for (const SceneCamera& c : s.cameras) s.depth_cameras.push_back(c.name);
  }

  // Cross-references: parents, attachment frames, look-at targets, stream names, triples.
  for (const SceneFrame& f : s.frames) {
    if (f.parent.empty()) continue;
    TP_THROW_UNLESS(s.frame_index_.count(f.parent),
                    file << ": frame '" << f.name << "' has unknown parent '" << f.parent << "'");
    if (f.motion.type == Motion::Type::kLookAt)
      TP_THROW_UNLESS(s.frame_index_.count(f.motion.look_at_frame),
                      file << ": frame '" << f.name << "' looks at unknown frame '"
                           << f.motion.look_at_frame << "'");
  }
  // Reject parent cycles.
  for (const SceneFrame& f : s.frames) {
    std::string cur = f.name;
    for (size_t depth = 0; !cur.empty(); ++depth) {
      TP_THROW_UNLESS(depth <= s.frames.size(),
                      file << ": frame '" << f.name << "' is in a parent cycle");
      cur = s.frames[s.frame_index_.at(cur)].parent;
    }
  }
  for (const SceneObject& o : s.objects)
    TP_THROW_UNLESS(s.frame_index_.count(o.frame), file << ": object '" << o.name
                                                        << "' is attached to unknown frame '"
                                                        << o.frame << "'");
  for (const std::string& stream : s.pose_streams) {
    const auto [a, b] = SplitTransformName(stream);
    TP_THROW_UNLESS(s.frame_index_.count(a) && s.frame_index_.count(b),
                    file << ": pose stream '" << stream << "' names an unknown frame");
  }
  s.MakeRig();  // validates the triples' camera names
  return s;
}

}  // namespace tp
