#include "local_station/site.h"

#include <filesystem>

#include "core/check.h"
#include "core/yaml.h"
#include "datasets/synthetic/motion.h"
#include "local_station/registration.h"

namespace tp::station {

namespace fs = std::filesystem;

namespace {

Eigen::Vector3d Vec3Field(const YamlNode& n) {
  const std::vector<double> v = n.AsDoubles();
  TP_THROW_UNLESS(v.size() == 3, n.Location() << ": needs 3 numbers, got " << v.size());
  for (double x : v) TP_THROW_UNLESS(std::isfinite(x), n.Location() << ": non-finite value");
  return {v[0], v[1], v[2]};
}

// A pose field: {translation, rpy_deg} or {matrix: 3x4} (datasets/synthetic/motion.h ParsePose);
// missing is an error here (a placement is never implicitly the identity).
Rigid3d PoseField(const YamlNode& parent, const std::string& key) {
  const YamlNode n = parent.Required(key);
  TP_THROW_UNLESS(n.Has("translation") || n.Has("rpy_deg") || n.Has("matrix"),
                  n.Location() << ": needs translation/rpy_deg or matrix");
  return ParsePose(n);
}

// A referenced file: relative to the site file's folder; must exist.
std::string FileField(const YamlNode& parent, const std::string& key, const fs::path& base) {
  const YamlNode n = parent.Required(key);
  const std::string s = n.AsString();
  TP_THROW_UNLESS(!s.empty(), n.Location() << ": empty path");
  const fs::path p = fs::path(s).is_absolute() ? fs::path(s) : base / s;
  // The error_code form: a path the OS refuses (too long, issue 17's fuzzer) is a bad field, not
  // a std::filesystem_error.
  std::error_code ec;
  TP_THROW_UNLESS(fs::exists(p, ec), n.Location() << ": " << p.string() << " does not exist"
                                                  << (ec ? " (" + ec.message() + ")" : ""));
  return p.lexically_normal().string();
}

Rigid3d ReadToolFromFiducials(const std::string& path, const std::string& where) {
  const YamlReader r(path);
  const YamlNode root = YamlNode::Root(r);
  const YamlNode n = root.Required("tool_from_fiducials");
  try {
    return RigidFromMatrix(n.AsMatrix(3, 4), n.Location());
  } catch (const InputError& e) {
    TP_THROW(where << ": " << e.what());
  }
}

}  // namespace

SiteConfig ParseSite(const std::string& text, const std::string& name,
                     const std::string& base_dir) {
  const YamlReader reader = YamlReader::FromString(text, name);
  const YamlNode root = YamlNode::Root(reader);
  const fs::path base(base_dir);
  SiteConfig s;
  s.path = name;
  const std::string format = root.GetString("format");
  TP_THROW_UNLESS(format == "tp_site/1", root.Required("format").Location()
                                             << ": unknown format '" << format
                                             << "' (this build reads tp_site/1)");
  s.name = root.GetString("name");
  s.robot_from_world = PoseField(root, "robot_from_world");

  const YamlNode ws = root.Required("workspace");
  s.workspace_min = Vec3Field(ws.Required("min")).cast<float>();
  s.workspace_max = Vec3Field(ws.Required("max")).cast<float>();
  TP_THROW_UNLESS((s.workspace_min.array() < s.workspace_max.array()).all(),
                  ws.Location() << ": min must be below max on every axis");

  s.contact_config = FileField(root, "contact", base);

  const YamlNode dev = root.Required("device");
  s.device_type = dev.GetString("type");
  TP_THROW_UNLESS(s.device_type == "simulated_wam",
                  dev.Required("type").Location()
                      << ": unknown device '" << s.device_type
                      << "' (this build drives simulated_wam; a real WAM plugs in as a "
                         "haptic::HapticDevice)");
  s.wam_config = FileField(dev, "wam", base);
  s.compensation = FileField(dev, "compensation", base);
  s.rate_hz = dev.GetDouble("rate_hz", 1000.0);
  TP_THROW_UNLESS(s.rate_hz >= 100 && s.rate_hz <= 10000,
                  dev.Location() << ".rate_hz: must be in [100, 10000], got " << s.rate_hz);

  s.hand_eye_file = FileField(root, "hand_eye", base);
  s.tool_from_fiducials =
      ReadToolFromFiducials(s.hand_eye_file, root.Required("hand_eye").Location());

  const YamlNode held = root.Required("held_object");
  s.object_size = Vec3Field(held.Required("size"));
  TP_THROW_UNLESS((s.object_size.array() > 0).all(), held.Location()
                                                         << ".size: every side must be > 0");
  s.tool_from_object = PoseField(held, "tool_from_object");

  // Contact with the other users' held objects (moving obstacles): optional, default Table 2's L.
  if (root.Has("other_users")) {
    const YamlNode ou = root["other_users"];
    s.other_user_stiffness = ou.GetDouble("stiffness", s.other_user_stiffness);
    s.other_user_damping = ou.GetDouble("damping", s.other_user_damping);
    TP_THROW_UNLESS(std::isfinite(s.other_user_stiffness) && s.other_user_stiffness > 0,
                    ou.Required("stiffness").Location()
                        << ": must be > 0 N/m, got " << s.other_user_stiffness);
    TP_THROW_UNLESS(std::isfinite(s.other_user_damping) && s.other_user_damping >= 0,
                    ou.Required("damping").Location()
                        << ": must be >= 0 N s/m, got " << s.other_user_damping);
  }

  const YamlNode target = root.Required("target");
  const YamlNode fid = target.Required("fiducials");
  TP_THROW_UNLESS(fid.IsSeq() && fid.size() == 4,
                  fid.Location() << ": needs the 4 fiducial centres, got " << fid.size());
  for (int i = 0; i < 4; ++i) s.fiducial_centers[i] = Vec3Field(fid.At(i));
  (void)MakeTargetLayout(s.fiducial_centers, fid.Location());  // throws unless a rectangle

  const YamlNode head = root.Required("head_camera");
  s.head_source = head.GetString("source");
  if (s.head_source == "dataset") {
    // Rendered data: it need not exist yet (the station checks it when it starts its vision).
    const std::string d = head.GetString("dataset");
    TP_THROW_UNLESS(!d.empty(), head.Required("dataset").Location() << ": empty path");
    s.head_dataset =
        (fs::path(d).is_absolute() ? fs::path(d) : base / d).lexically_normal().string();
    if (head.Has("calibration")) s.head_calibration = FileField(head, "calibration", base);
    const std::string sync = head.GetString("sync", "session");
    TP_THROW_UNLESS(sync == "session" || sync == "free",
                    head.Location() << ".sync: 'session' or 'free', got '" << sync << "'");
    s.head_sync_session = sync == "session";
  } else {
    TP_THROW_UNLESS(s.head_source == "none", head.Required("source").Location()
                                                 << ": 'dataset' or 'none', got '" << s.head_source
                                                 << "'");
  }

  const YamlNode ov = root.Required("overlay");
  s.overlay_min = Vec3Field(ov.Required("box_min")).cast<float>();
  s.overlay_max = Vec3Field(ov.Required("box_max")).cast<float>();
  TP_THROW_UNLESS((s.overlay_min.array() < s.overlay_max.array()).all(),
                  ov.Location() << ": box_min must be below box_max on every axis");
  s.eye_offset_m = ov.GetDouble("eye_offset_m", 0.065);
  if (ov.Has("robot_hide")) {
    s.robot_hide_radius = ov["robot_hide"].GetDouble("radius");
    s.robot_hide_length = ov["robot_hide"].GetDouble("length");
    TP_THROW_UNLESS(s.robot_hide_radius > 0 && s.robot_hide_length > 0,
                    ov["robot_hide"].Location() << ": radius and length must be > 0");
  }

  const YamlNode user = root.Required("simulated_user");
  s.user_scene = FileField(user, "scene", base);
  s.user_object = user.GetString("object");
  s.user_start = Vec3Field(user.Required("start"));
  const YamlNode wps = user.Required("waypoints");
  TP_THROW_UNLESS(wps.IsSeq() && wps.size() >= 1, wps.Location() << ": needs at least 1 waypoint");
  for (int i = 0; i < wps.size(); ++i) {
    const YamlNode w = wps.At(i);
    SiteWaypoint p;
    p.to_in_world = Vec3Field(w.Required("to"));
    p.seconds = w.GetDouble("s");
    TP_THROW_UNLESS(p.seconds > 0 && std::isfinite(p.seconds),
                    w.Required("s").Location() << ": must be > 0 s, got " << p.seconds);
    p.phase = w.GetString("phase");
    s.user_path.push_back(p);
  }
  s.user_max_force = user.GetDouble("max_force", 25.0);
  TP_THROW_UNLESS(s.user_max_force > 0,
                  user.Location() << ".max_force: must be > 0 N, got " << s.user_max_force);
  if (user.Has("waits_for_tool")) {
    const YamlNode w = user["waits_for_tool"];
    s.user_lead_slow = w.GetDouble("lead_slow");
    s.user_lead_stop = w.GetDouble("lead_stop");
    s.user_give_up_after = w.GetDouble("give_up_after");
    s.user_wiggle_m = w.GetDouble("wiggle_m", 0.0);
    TP_THROW_UNLESS(std::isfinite(s.user_wiggle_m) && s.user_wiggle_m >= 0,
                    w.Location() << ".wiggle_m: must be >= 0 m, got " << s.user_wiggle_m);
    TP_THROW_UNLESS(std::isfinite(s.user_lead_slow) && s.user_lead_slow > 0,
                    w.Required("lead_slow").Location()
                        << ": must be > 0 m, got " << s.user_lead_slow);
    TP_THROW_UNLESS(std::isfinite(s.user_lead_stop) && s.user_lead_stop > s.user_lead_slow,
                    w.Required("lead_stop").Location()
                        << ": must be > lead_slow (" << s.user_lead_slow << " m), got "
                        << s.user_lead_stop);
    TP_THROW_UNLESS(s.user_give_up_after > 0, w.Required("give_up_after").Location()
                                                  << ": must be > 0 s, got "
                                                  << s.user_give_up_after);
  }
  const std::string task = user.GetString("task", "dock");
  TP_THROW_UNLESS(task == "dock" || task == "path",
                  user.Required("task").Location() << ": 'dock' or 'path', got '" << task << "'");
  s.user_docks = task == "dock";
  if (!s.user_docks) {
    TP_THROW_UNLESS(!user.Has("docked_when"), user["docked_when"].Location()
                                                  << ": only for task 'dock' (this user's task "
                                                     "is 'path': nothing is judged)");
    return s;
  }
  const YamlNode docked = user.Required("docked_when");
  const std::string axis = docked.GetString("axis");
  TP_THROW_UNLESS(axis == "x" || axis == "y" || axis == "z",
                  docked.Required("axis").Location() << ": x, y or z, got '" << axis << "'");
  s.docked_axis = axis[0] - 'x';
  s.docked_above = docked.GetDouble("above");
  return s;
}

SiteConfig LoadSite(const std::string& path) {
  TP_THROW_UNLESS(fs::exists(path), path << ": site file not found");
  const fs::path p = fs::absolute(path);
  return ParseSite(ReadTextFile(path), path, p.parent_path().string());
}

std::string DefaultSitePath() { return std::string(TP_SITE_DIR) + "/docking_site.yaml"; }

}  // namespace tp::station
