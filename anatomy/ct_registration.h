// Registration of the CT to the acquired patient (issue 16 part 3), with PCL.
//
//   CtRegistration reg(ct_skin_points_in_ct, options);      // once per CT: model features
//   CtRegistrationResult r = reg.Register(observed_in_world);  // coarse + fine, any initial pose
//   r = reg.Refine(observed_in_world, r.world_from_ct);        // re-registration after a motion
//   if (!r.used) { /* r.reason says why; r.world_from_ct is the previous pose */ }
//
// Coarse: both point sets are voxel-downsampled (coarse_voxel_m), normals are estimated (PCL
// NormalEstimation, normal_radius_m), FPFH features computed (Rusu et al. 2009, feature_radius_m),
// and a rigid transform found by PCL's SampleConsensusPrerejective (Buch et al. 2013: RANSAC on
// feature correspondences with a polygonal pre-rejection of bad samples). Fine: point-to-plane ICP
// (Chen and Medioni 1992; PCL's IterativeClosestPointWithNormals) on the finer voxel grid.
//
// The estimate maps observed points onto the CT skin (ct_from_world); the result is stated as
// world_from_ct. Fitness is the fraction of the (fine-voxel) observed points with a CT-skin point
// (on the score_voxel_m grid) within fine_max_distance_m, inlier RMSE the RMS of those distances
// (Open3D's definitions, with the observed points as the source). A result with fitness <
// min_fitness or RMSE > max_rmse_m is not used: `used` is false, `reason` names the bound, and
// world_from_ct keeps the previous pose.
//
// Single-threaded: PCL's non-OMP estimators, and every call limits the calling thread's OpenMP
// parallel regions to one thread (omp_set_num_threads(1): PCL's k-d tree otherwise asks FLANN to
// use every core for each query). Not thread-safe: one registration at a time.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "calib/rigid_transform.h"

namespace tp {

struct CtRegistrationOptions {
  // Coarse (FPFH + SampleConsensusPrerejective).
  double coarse_voxel_m = 0.010;         // voxel grid of both sets for the features
  double normal_radius_m = 0.020;        // normal estimation radius
  double feature_radius_m = 0.050;       // FPFH radius
  int ransac_iterations = 10000;         // SampleConsensusPrerejective's iterations (all run)
  int correspondence_randomness = 3;     // nearest features to pick a correspondence from
  double similarity_threshold = 0.9;     // polygonal edge-length similarity (pre-rejection)
  double coarse_max_distance_m = 0.015;  // inlier distance of the coarse hypothesis (1.5 voxels)
  double coarse_inlier_fraction = 0.25;  // hypotheses with fewer inliers are rejected
  // Fine (point-to-plane ICP).
  double fine_voxel_m = 0.004;         // voxel grid of the observed set (model: same grid)
  double fine_max_distance_m = 0.005;  // ICP correspondence distance, also the fitness threshold
  int fine_iterations = 30;            // ICP's maximum iterations
  double fine_epsilon_m = 2e-5;        // ICP stops when an iteration moves less than this
  // Outlier removal on the observed set (PCL StatisticalOutlierRemoval after the voxel grid).
  int outlier_neighbours = 8;  // k of the mean neighbour distance; 0 = no removal
  double outlier_std = 2.0;    // points beyond mean + outlier_std * sigma are removed
  // Acceptance. Fitness and RMSE are measured against the CT skin on this finer grid, so that the
  // RMSE reflects the data's noise rather than the model's sampling.
  double score_voxel_m = 0.0015;
  // Measured (tp_bench_registration, 1 mm noise, 2 % outliers): right poses 0.988-0.992 and
  // 0.88-0.97 mm, wrong ones that looser bounds accepted 0.91-0.92 and 1.8-1.9 mm, a box 0.3.
  double min_fitness = 0.95;   // fraction of observed points near the CT skin
  double max_rmse_m = 0.0015;  // inlier RMSE bound: 1.5 x the rig's depth noise (about 1 mm)
  unsigned seed = 42;          // RANSAC's random sampling
  // Throws tp::InputError naming the field for a value out of range.
  void Check() const;
};

struct CtRegistrationResult {
  bool used = false;         // accepted: within the fitness and RMSE bounds
  std::string reason;        // why not used ("" when used)
  Rigid3d world_from_ct;     // the accepted estimate, or the previous pose when not used
  Rigid3d estimate;          // what the registration found, used or not
  double fitness = 0;        // see the header comment
  double inlier_rmse_m = 0;  // metres
  double coarse_s = 0;       // coarse stage (features of the observed set, RANSAC), seconds
  double fine_s = 0;         // fine stage (ICP) and the evaluation, seconds
  // Parts: observed normals + FPFH, RANSAC; fine voxel grid + outlier removal, ICP iterations.
  double features_s = 0, ransac_s = 0, fine_prepare_s = 0, icp_s = 0;
  int observed_coarse = 0;  // observed points after the coarse voxel grid and outlier removal
  int observed_fine = 0;    // after the fine voxel grid and outlier removal
};

class CtRegistration {
 public:
  // `ct_skin_points`: the CT skin surface (e.g. its vertices), CT frame, metres. Computes the
  // model's normals and features once (model_setup_s). Throws tp::InputError for bad options or
  // fewer than 100 points.
  CtRegistration(const std::vector<Eigen::Vector3d>& ct_skin_points,
                 const CtRegistrationOptions& options = {});
  ~CtRegistration();
  CtRegistration(const CtRegistration&) = delete;
  CtRegistration& operator=(const CtRegistration&) = delete;

  // Coarse + fine from no prior pose. `previous_world_from_ct` is what world_from_ct keeps when
  // the result is not used.
  CtRegistrationResult Register(const std::vector<Eigen::Vector3d>& observed_in_world,
                                const Rigid3d& previous_world_from_ct = {}) const;
  // Fine only, from the previous pose (re-registration after a small motion).
  CtRegistrationResult Refine(const std::vector<Eigen::Vector3d>& observed_in_world,
                              const Rigid3d& previous_world_from_ct) const;
  // Evaluates a given pose with the same fitness / RMSE definitions (no registration).
  void Evaluate(const std::vector<Eigen::Vector3d>& observed_in_world, const Rigid3d& world_from_ct,
                double* fitness, double* inlier_rmse_m) const;

  double model_setup_s() const;
  int model_points_coarse() const;
  int model_points_fine() const;
  const CtRegistrationOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Target registration error: |estimate * p - truth * p| for each target point p (CT frame),
// metres.
std::vector<double> TargetRegistrationErrors(const std::vector<Eigen::Vector3d>& targets_in_ct,
                                             const Rigid3d& estimate_world_from_ct,
                                             const Rigid3d& truth_world_from_ct);

}  // namespace tp
