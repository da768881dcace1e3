// Rig calibration through COLMAP (structure from motion on the CPU), then a Ceres bundle adjustment
// that keeps the rig rigid across shots. See apps/tp_calibrate/rig_command.cc for the command line.
//
// Input: S >= 1 synchronized shots of a textured scene by the rig's N cameras (image files per shot
// and camera). COLMAP (feature_extractor, exhaustive_matcher, mapper, model_converter) reconstructs
// every image's pose up to a similarity; the model is imported from its text form, scaled to metres
// and aligned to the world frame with a known reference (a known distance between two camera
// centres, or known world positions of reference points / camera centres), then refined by a bundle
// adjustment whose unknowns are one world_from_cam per camera and one world_from_shot per shot (the
// rig moves rigidly between shots), optionally the intrinsics, and the 3D points.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "calib/rig.h"

namespace tp {

struct RigCalibrationOptions {
  std::string colmap = "colmap";  // executable
  std::string work_dir;           // COLMAP database, images and models go here (created)
  bool fixed_intrinsics =
      true;  // hold each camera's intrinsics from `initial` fixed in COLMAP and BA
  int min_registered_images = 0;  // 0 = all images must register
  // Alignment reference: world positions of some camera centres (name -> position) at shot 0.
  std::vector<std::pair<std::string, Eigen::Vector3d>> known_centers;
  // Or a known distance between two camera centres (metres) when no positions are known.
  std::string distance_camera_a, distance_camera_b;
  double distance_m = 0;
  bool verbose = true;          // progress on stderr; COLMAP's own log goes to work_dir/colmap.log
  int max_features = 8192;      // --SiftExtraction.max_num_features
  int ba_max_iterations = 100;  // Ceres bundle adjustment
  void Check() const;           // throws tp::InputError naming the field
};

struct RigCalibrationReport {
  Rig rig;  // the calibrated rig (triples copied from `initial`)
  int registered_images = 0, total_images = 0;
  std::vector<std::string> unregistered;  // image names COLMAP could not register
  double colmap_reprojection_px = 0;      // mean reprojection error reported by the imported model
  double ba_initial_rms_px = 0, ba_final_rms_px = 0;
  int points = 0;
  std::string log_path;  // COLMAP's log
};

// images[shot][camera index in `initial`] = image path. `initial` gives the camera names, image
// sizes, intrinsics (used when fixed_intrinsics) and triples; its poses are ignored. Throws
// InputError naming the images at fault: unreadable images, sizes that differ from the rig, COLMAP
// missing, too few registered images, several disconnected models.
RigCalibrationReport CalibrateRigWithColmap(const Rig& initial,
                                            const std::vector<std::vector<std::string>>& images,
                                            const RigCalibrationOptions& options);

// COLMAP's text model (model_converter --output_type TXT), as written by COLMAP: pixel coordinates
// in COLMAP's convention (centre of the top-left pixel at (0.5, 0.5); OpenCV's is (0, 0)).
struct ColmapCamera {
  int id = 0;
  std::string model;  // PINHOLE, OPENCV, FULL_OPENCV, ...
  int width = 0, height = 0;
  std::vector<double> params;
};
struct ColmapImage {
  int id = 0;
  Rigid3d cam_from_world;  // QW QX QY QZ TX TY TZ
  int camera_id = 0;
  std::string name;
  std::vector<Eigen::Vector2d> xy;   // points2D
  std::vector<int64_t> point3d_ids;  // -1 where not triangulated
};
struct ColmapPoint {
  int64_t id = 0;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  double error = 0;
};
struct ColmapModel {
  std::map<int, ColmapCamera> cameras;
  std::map<int, ColmapImage> images;
  std::map<int64_t, ColmapPoint> points;
};
// Reads cameras.txt, images.txt and points3D.txt from `dir`; throws InputError naming the file and
// line at fault.
ColmapModel ReadColmapTextModel(const std::string& dir);

// Runs `colmap ARGS`, appending its output to `log`; throws InputError when colmap cannot be run or
// the step fails (naming the step and the log). Shell quoting of paths inside ARGS is the caller's
// (use ShellQuote).
void RunColmapCommand(const std::string& colmap, const std::string& log, const std::string& args,
                      const std::string& step);
std::string ShellQuote(const std::string& s);

}  // namespace tp
