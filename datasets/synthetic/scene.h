// The synthetic world's scene description, loaded from a scene file (YAML).
//
// A scene is a tree of named frames rooted at `world`, each with a motion relative to its parent;
// textured triangle-mesh objects attached to frames; square colour markers (fiducials); and
// cameras, which are frames too. Every object carries an id that the renderer writes into the mask
// images. The file format is documented in datasets/synthetic/README.md; the shipped scenes are in
// datasets/synthetic/scenes/. Errors name the file and the field.
#pragma once

#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "calib/rig.h"
#include "datasets/synthetic/motion.h"
#include "datasets/synthetic/texture.h"

namespace tp {

struct Mesh {
  std::vector<Eigen::Vector3f> vertices;   // object frame, metres
  std::vector<Eigen::Vector2f> uv;         // per vertex, metres (texture coordinates)
  std::vector<Eigen::Vector3i> triangles;  // vertex indices, counter-clockwise seen from outside

  // Appends `other` with its vertices mapped by `this_from_other`, uv shifted by `uv_offset`.
  void Append(const Mesh& other, const Rigid3d& this_from_other = {},
              const Eigen::Vector2f& uv_offset = Eigen::Vector2f::Zero());
};

// Meshes of the primitive shapes, centred on the origin.
Mesh MakeBox(const Eigen::Vector3d& size);                      // axis-aligned box
Mesh MakeQuad(double size_x, double size_y);                    // in z = 0, normal +z
Mesh MakeCylinder(double radius, double length, int segments);  // axis z, capped

struct SceneFrame {
  std::string name;
  std::string parent;  // "" only for the root "world"
  Motion motion;       // parent_from_frame(t)
};

struct SceneObject {
  std::string name;
  int id = 0;         // mask label 1..255
  std::string frame;  // frame the mesh is attached to
  Mesh mesh;          // in that frame (the object's pose already applied)
  Texture texture;
  bool is_marker = false;
};

struct Marker {
  std::string name;
  std::string frame;
  std::string color;  // "green" or "red" (or any name), for detectors
  Eigen::Vector3d
      center;  // centre in `frame` as rendered (0.5 mm above the given surface point), m
  Eigen::Vector3d normal;  // unit normal in `frame` (the side it faces)
  double size = 0.02;      // side length, metres
  int object_id = 0;       // its id in the masks
};

struct SceneCamera {
  std::string name;  // also the name of its frame
  PinholeCamera camera;
  int antialias = 1;  // edge-adaptive supersampling: n x n samples at object edges
};

struct SceneLight {
  Eigen::Vector3d direction_to_light = Eigen::Vector3d(0.3, -0.5, 1.0).normalized();  // world
  float ambient = 0.35f;
  float diffuse = 0.75f;
  bool shadows = true;
};

struct SensorNoise {
  double sigma = 0;       // additive Gaussian noise, grey levels (0..255 scale)
  double blur_sigma = 0;  // Gaussian blur before noise, pixels
};

class Scene {
 public:
  std::string name;
  std::string file;  // where it was loaded from
  double fps = 10;
  int num_frames = 10;
  uint32_t seed = 1;
  SceneLight light;
  SensorNoise noise;
  Eigen::Vector3f background{0.1f, 0.1f, 0.1f};
  std::vector<SceneFrame> frames;  // frames[0] is "world"
  std::vector<SceneObject> objects;
  std::vector<Marker> markers;
  std::vector<SceneCamera> cameras;
  std::vector<std::array<std::string, 4>> triples;  // name, reference, partner0, partner1
  std::vector<std::string> pose_streams;            // a_from_b names to record
  std::vector<std::string> depth_cameras;  // cameras whose depth is recorded (default: all)

  bool RecordsDepth(const std::string& camera) const {
    return std::find(depth_cameras.begin(), depth_cameras.end(), camera) != depth_cameras.end();
  }

  double TimeOfFrame(int64_t frame) const { return static_cast<double>(frame) / fps; }
  const SceneFrame& frame(const std::string& name) const;
  // world_from_frame at time t (cameras included).
  Rigid3d WorldFrom(const std::string& frame, double t) const;
  // a_from_b at time t.
  Rigid3d Transform(const std::string& a, const std::string& b, double t) const;
  // a_from_b from a stream name "a_from_b"; throws if it names unknown frames.
  Rigid3d StreamPose(const std::string& stream, double t) const;
  // True if the frame or any ancestor moves.
  bool IsDynamic(const std::string& frame) const;
  // The rig of the scene's cameras with their poses at time t.
  Rig MakeRig(double t = 0) const;
  const SceneCamera& camera(const std::string& name) const;
  SceneFrame& mutable_frame(const std::string& name);

  // Builds scenes in code: an empty scene with only "world", and frames added under known parents
  // (throws InputError for a duplicate name or an unknown parent).
  static Scene Empty(const std::string& name);
  void AddFrame(const std::string& name, const std::string& parent, const Motion& motion);

 private:
  friend Scene ParseScene(const std::string&, const std::string&);
  std::map<std::string, int> frame_index_;
};

Scene LoadScene(const std::string& path);
Scene ParseScene(const std::string& yaml_text, const std::string& name_for_messages);

// Splits "a_from_b" into {a, b}; throws if the name has no "_from_".
std::pair<std::string, std::string> SplitTransformName(const std::string& name);

}  // namespace tp
