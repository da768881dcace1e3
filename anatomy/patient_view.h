// The acquired patient as the remote rig would see it, for the registration tests and benchmark
// (issue 16 part 3): a surface mesh placed in the world, sampled by ray casting (Embree 3) from the
// seven camera positions of the remote rig, first hits only (what a camera can see), with
// stereo-like noise along each ray and uniform outliers around the patient.
//
// Not a renderer: no images, no stereo matching. Each camera casts one ray every `pixel_stride`
// pixels of a 620 px focal length pinhole aimed at the mesh's bounding-box centre, over the cone
// that holds the mesh's bounding sphere. A hit seen at a grazing angle (the ray within
// `max_incidence_deg` of the surface's tangent plane) is dropped, as stereo matching fails there.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <vector>

#include "anatomy/surface_mesh.h"

namespace tp {

// The seven camera centres of the remote rig (datasets/synthetic/scenes/docking_remote.yaml,
// `cameras[*].pose.eye`), world frame, metres: a lower row cam0 cam2 cam4 cam6 at z = 1.10 m and
// an upper row cam1 cam3 cam5 at z = 1.25 m, on an arc about 1 m in front of (0, 0.05, 0.81).
std::vector<Eigen::Vector3d> RemoteRigCameraEyes();

// Ray casting against one triangle mesh (Embree 3, one scene). Thread-compatible: one caster may
// be used by several threads for Cast (Embree's queries are re-entrant).
class MeshRayCaster {
 public:
  // Throws tp::InputError when the mesh has no triangles or an index out of range.
  explicit MeshRayCaster(const SurfaceMesh& mesh);
  ~MeshRayCaster();
  MeshRayCaster(const MeshRayCaster&) = delete;
  MeshRayCaster& operator=(const MeshRayCaster&) = delete;

  // First hit along origin + t * direction (direction unit), t in (t_min, t_max). Returns false if
  // none; else *t and *unit_normal (geometric, facing the ray's origin side as the mesh winds it).
  bool Cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double* t,
            Eigen::Vector3d* unit_normal, double t_min = 0,
            double t_max = std::numeric_limits<double>::infinity()) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct RigViewOptions {
  std::vector<Eigen::Vector3d> camera_eyes = RemoteRigCameraEyes();  // world frame, metres
  double focal_px = 620;           // the rig's focal length (docking_remote.yaml)
  int pixel_stride = 2;            // one ray every `pixel_stride` pixels
  double range_sigma_m = 0.001;    // Gaussian noise along each ray (stereo depth noise), metres
  double max_incidence_deg = 75;   // hits at a larger angle from the surface normal are dropped
  double outlier_fraction = 0.02;  // outliers added, as a fraction of the visible points
  double outlier_margin_m = 0.05;  // outliers uniform in the mesh's box grown by this margin
  unsigned seed = 1;               // noise and outliers
  // Throws tp::InputError naming the field.
  void Check() const;
};

struct RigViewReport {
  std::vector<int> points_per_camera;  // visible points each camera contributed
  int outliers = 0;
};

// The points the rig sees of `mesh_in_world` (already placed in the world frame).
std::vector<Eigen::Vector3d> ViewFromRig(const SurfaceMesh& mesh_in_world,
                                         const RigViewOptions& options,
                                         RigViewReport* report = nullptr);

}  // namespace tp
