#include "anatomy/ct_registration.h"

#include <omp.h>
#include <pcl/features/fpfh.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/sample_consensus_prerejective.h>
#include <pcl/search/kdtree.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "core/check.h"

namespace tp {
namespace {

using PointT = pcl::PointNormal;
using Cloud = pcl::PointCloud<PointT>;
using Features = pcl::PointCloud<pcl::FPFHSignature33>;

// PCL's KdTreeFLANN asks FLANN for every query with cores = 0 ("all cores"): each nearest-neighbour
// query then opens an OpenMP parallel region over every core, which is slower for single queries
// and breaks the one-core contract. Limits this thread's parallel regions to one thread (the
// setting is the calling thread's, OpenMP's nthreads-var; other threads are not affected).
void OneThread() { omp_set_num_threads(1); }

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Cloud::Ptr ToCloud(const std::vector<Eigen::Vector3d>& points) {
  Cloud::Ptr c(new Cloud);
  c->reserve(points.size());
  for (const auto& p : points) {
    PointT q;
    q.x = static_cast<float>(p.x());
    q.y = static_cast<float>(p.y());
    q.z = static_cast<float>(p.z());
    q.normal_x = q.normal_y = q.normal_z = 0;
    c->push_back(q);
  }
  return c;
}

Cloud::Ptr Downsample(const Cloud::Ptr& in, double voxel) {
  Cloud::Ptr out(new Cloud);
  pcl::VoxelGrid<PointT> grid;
  grid.setInputCloud(in);
  const auto v = static_cast<float>(voxel);
  grid.setLeafSize(v, v, v);
  grid.filter(*out);
  return out;
}

Cloud::Ptr RemoveOutliers(const Cloud::Ptr& in, const CtRegistrationOptions& o) {
  if (o.outlier_neighbours <= 0) return in;
  Cloud::Ptr out(new Cloud);
  pcl::StatisticalOutlierRemoval<PointT> sor;
  sor.setInputCloud(in);
  sor.setMeanK(o.outlier_neighbours);
  sor.setStddevMulThresh(o.outlier_std);
  sor.filter(*out);
  return out;
}

// Normals by PCA over `radius`, oriented towards `viewpoint` when given (the observed points: the
// cameras are outside), else away from the centroid (the CT skin is a closed-ish head surface).
void EstimateNormals(const Cloud::Ptr& cloud, double radius, const Eigen::Vector3f* viewpoint) {
  pcl::NormalEstimation<PointT, PointT> ne;
  ne.setInputCloud(cloud);
  pcl::search::KdTree<PointT>::Ptr tree(new pcl::search::KdTree<PointT>);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(radius);
  Eigen::Vector4f centroid;
  pcl::compute3DCentroid(*cloud, centroid);
  const Eigen::Vector3f vp = viewpoint != nullptr ? *viewpoint : centroid.head<3>();
  ne.setViewPoint(vp.x(), vp.y(), vp.z());
  ne.compute(*cloud);
  for (auto& p : cloud->points) {
    if (!std::isfinite(p.normal_x)) {
      p.normal_x = p.normal_y = 0;
      p.normal_z = 1;
    }
    if (viewpoint == nullptr) {  // PCL turned them towards the centroid: turn them outwards
      p.normal_x = -p.normal_x;
      p.normal_y = -p.normal_y;
      p.normal_z = -p.normal_z;
    }
  }
}

Features::Ptr ComputeFpfh(const Cloud::Ptr& cloud, double radius) {
  Features::Ptr f(new Features);
  pcl::FPFHEstimation<PointT, PointT, pcl::FPFHSignature33> est;
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  pcl::search::KdTree<PointT>::Ptr tree(new pcl::search::KdTree<PointT>);
  est.setSearchMethod(tree);
  est.setRadiusSearch(radius);
  est.compute(*f);
  return f;
}

}  // namespace

void CtRegistrationOptions::Check() const {
  auto positive = [](double v, const char* name) {
    TP_THROW_UNLESS(std::isfinite(v) && v > 0,
                    "CtRegistrationOptions: " << name << " " << v << " must be > 0");
  };
  positive(coarse_voxel_m, "coarse_voxel_m");
  positive(normal_radius_m, "normal_radius_m");
  positive(feature_radius_m, "feature_radius_m");
  positive(coarse_max_distance_m, "coarse_max_distance_m");
  positive(fine_voxel_m, "fine_voxel_m");
  positive(fine_max_distance_m, "fine_max_distance_m");
  positive(max_rmse_m, "max_rmse_m");
  positive(fine_epsilon_m, "fine_epsilon_m");
  positive(score_voxel_m, "score_voxel_m");
  TP_THROW_UNLESS(ransac_iterations >= 1, "CtRegistrationOptions: ransac_iterations < 1");
  TP_THROW_UNLESS(correspondence_randomness >= 1,
                  "CtRegistrationOptions: correspondence_randomness < 1");
  TP_THROW_UNLESS(similarity_threshold >= 0 && similarity_threshold < 1,
                  "CtRegistrationOptions: similarity_threshold outside [0, 1)");
  TP_THROW_UNLESS(coarse_inlier_fraction >= 0 && coarse_inlier_fraction <= 1,
                  "CtRegistrationOptions: coarse_inlier_fraction outside [0, 1]");
  TP_THROW_UNLESS(fine_iterations >= 1, "CtRegistrationOptions: fine_iterations < 1");
  TP_THROW_UNLESS(min_fitness >= 0 && min_fitness <= 1,
                  "CtRegistrationOptions: min_fitness outside [0, 1]");
  TP_THROW_UNLESS(outlier_std > 0, "CtRegistrationOptions: outlier_std must be > 0");
}

struct CtRegistration::Impl {
  CtRegistrationOptions options;
  Cloud::Ptr model_coarse, model_fine;
  Features::Ptr model_features;
  pcl::search::KdTree<PointT>::Ptr model_fine_tree;
  Cloud::Ptr model_score;
  pcl::search::KdTree<PointT>::Ptr model_score_tree;
  double setup_s = 0;

  // Observed points of the coarse and fine grids, outliers removed, normals towards the rig.
  Cloud::Ptr Prepare(const std::vector<Eigen::Vector3d>& observed, double voxel) const {
    Cloud::Ptr c = RemoveOutliers(Downsample(ToCloud(observed), voxel), options);
    return c;
  }

  // Fitness and inlier RMSE of `observed_fine` mapped by ct_from_world onto the model.
  void Score(const Cloud& observed_fine, const Eigen::Matrix4f& ct_from_world, double* fitness,
             double* rmse) const {
    std::vector<int> idx(1);
    std::vector<float> d2(1);
    int inliers = 0;
    double sum = 0;
    const double max_d2 = options.fine_max_distance_m * options.fine_max_distance_m;
    for (const auto& p : observed_fine.points) {
      PointT q = p;
      q.getVector4fMap() = ct_from_world * Eigen::Vector4f(p.x, p.y, p.z, 1);
      if (model_score_tree->nearestKSearch(q, 1, idx, d2) == 1 && d2[0] <= max_d2) {
        ++inliers;
        sum += d2[0];
      }
    }
    *fitness = observed_fine.empty() ? 0 : static_cast<double>(inliers) / observed_fine.size();
    *rmse = inliers > 0 ? std::sqrt(sum / inliers) : std::numeric_limits<double>::infinity();
  }

  // Fine stage from `ct_from_world`, then the acceptance bounds.
  void Fine(const std::vector<Eigen::Vector3d>& observed, Eigen::Matrix4f ct_from_world,
            const Rigid3d& previous, CtRegistrationResult* r) const {
    const auto t0 = std::chrono::steady_clock::now();
    Cloud::Ptr obs = Prepare(observed, options.fine_voxel_m);
    r->observed_fine = static_cast<int>(obs->size());
    r->fine_prepare_s = SecondsSince(t0);
    if (obs->size() >= 10) {
      pcl::IterativeClosestPointWithNormals<PointT, PointT> icp;
      icp.setInputSource(obs);
      icp.setInputTarget(model_fine);
      icp.setSearchMethodTarget(model_fine_tree, /*force_no_recompute=*/true);
      icp.setMaxCorrespondenceDistance(options.fine_max_distance_m);
      icp.setMaximumIterations(options.fine_iterations);
      icp.setTransformationEpsilon(options.fine_epsilon_m * options.fine_epsilon_m);

      Cloud aligned;
      icp.align(aligned, ct_from_world);
      if (icp.hasConverged()) ct_from_world = icp.getFinalTransformation();
    }
    r->icp_s = SecondsSince(t0) - r->fine_prepare_s;
    Score(*obs, ct_from_world, &r->fitness, &r->inlier_rmse_m);
    const Eigen::Matrix4d m = ct_from_world.cast<double>();
    Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
    R = svd.matrixU() * svd.matrixV().transpose();  // re-orthonormalise the float estimate
    r->estimate = Rigid3d(R, m.topRightCorner<3, 1>()).Inverse();
    std::ostringstream why;
    if (r->fitness < options.min_fitness) {
      why << "fitness " << r->fitness << " < min_fitness " << options.min_fitness;
    } else if (!(r->inlier_rmse_m <= options.max_rmse_m)) {
      why << "inlier RMSE " << r->inlier_rmse_m * 1e3 << " mm > max_rmse_m "
          << options.max_rmse_m * 1e3 << " mm";
    }
    r->reason = why.str();
    r->used = r->reason.empty();
    r->world_from_ct = r->used ? r->estimate : previous;
    r->fine_s = SecondsSince(t0);
  }
};

CtRegistration::CtRegistration(const std::vector<Eigen::Vector3d>& ct_skin_points,
                               const CtRegistrationOptions& options)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  OneThread();
  TP_THROW_UNLESS(ct_skin_points.size() >= 100, "CtRegistration: the CT skin has "
                                                    << ct_skin_points.size()
                                                    << " points; at least 100 are needed");
  const auto t0 = std::chrono::steady_clock::now();
  impl_->options = options;
  const Cloud::Ptr all = ToCloud(ct_skin_points);
  impl_->model_coarse = Downsample(all, options.coarse_voxel_m);
  EstimateNormals(impl_->model_coarse, options.normal_radius_m, nullptr);
  impl_->model_features = ComputeFpfh(impl_->model_coarse, options.feature_radius_m);
  impl_->model_fine = Downsample(all, options.fine_voxel_m);
  EstimateNormals(impl_->model_fine, options.normal_radius_m, nullptr);
  impl_->model_fine_tree.reset(new pcl::search::KdTree<PointT>);
  impl_->model_fine_tree->setInputCloud(impl_->model_fine);
  impl_->model_score = Downsample(all, options.score_voxel_m);
  impl_->model_score_tree.reset(new pcl::search::KdTree<PointT>);
  impl_->model_score_tree->setInputCloud(impl_->model_score);
  impl_->setup_s = SecondsSince(t0);
}

CtRegistration::~CtRegistration() = default;

double CtRegistration::model_setup_s() const { return impl_->setup_s; }
int CtRegistration::model_points_coarse() const {
  return static_cast<int>(impl_->model_coarse->size());
}
int CtRegistration::model_points_fine() const {
  return static_cast<int>(impl_->model_fine->size());
}
const CtRegistrationOptions& CtRegistration::options() const { return impl_->options; }

CtRegistrationResult CtRegistration::Register(const std::vector<Eigen::Vector3d>& observed,
                                              const Rigid3d& previous) const {
  const CtRegistrationOptions& o = impl_->options;
  OneThread();
  CtRegistrationResult r;
  const auto t0 = std::chrono::steady_clock::now();
  Cloud::Ptr obs = impl_->Prepare(observed, o.coarse_voxel_m);
  r.observed_coarse = static_cast<int>(obs->size());
  Eigen::Matrix4f ct_from_world = Eigen::Matrix4f::Identity();
  if (obs->size() >= 10) {
    // The cameras look from outside: orient the observed normals away from the points' centroid
    // too, as the model's (the rig surrounds the front half; the head is convex enough).
    EstimateNormals(obs, o.normal_radius_m, nullptr);
    const Features::Ptr obs_features = ComputeFpfh(obs, o.feature_radius_m);
    r.features_s = SecondsSince(t0);
    pcl::SampleConsensusPrerejective<PointT, PointT, pcl::FPFHSignature33> sac;
    sac.setInputSource(obs);
    sac.setSourceFeatures(obs_features);
    sac.setInputTarget(impl_->model_coarse);
    sac.setTargetFeatures(impl_->model_features);
    sac.setMaximumIterations(o.ransac_iterations);
    sac.setNumberOfSamples(3);
    sac.setCorrespondenceRandomness(o.correspondence_randomness);
    sac.setSimilarityThreshold(static_cast<float>(o.similarity_threshold));
    sac.setMaxCorrespondenceDistance(o.coarse_max_distance_m);
    sac.setInlierFraction(static_cast<float>(o.coarse_inlier_fraction));
    std::srand(o.seed);  // PCL's sample consensus draws with std::rand
    Cloud aligned;
    sac.align(aligned);
    if (sac.hasConverged()) ct_from_world = sac.getFinalTransformation();
  }
  r.coarse_s = SecondsSince(t0);
  r.ransac_s = r.coarse_s - r.features_s;
  impl_->Fine(observed, ct_from_world, previous, &r);
  return r;
}

CtRegistrationResult CtRegistration::Refine(const std::vector<Eigen::Vector3d>& observed,
                                            const Rigid3d& previous) const {
  OneThread();
  CtRegistrationResult r;
  impl_->Fine(observed, previous.Inverse().ToMatrix4().cast<float>(), previous, &r);
  return r;
}

void CtRegistration::Evaluate(const std::vector<Eigen::Vector3d>& observed,
                              const Rigid3d& world_from_ct, double* fitness, double* rmse) const {
  OneThread();
  Cloud::Ptr obs = impl_->Prepare(observed, impl_->options.fine_voxel_m);
  impl_->Score(*obs, world_from_ct.Inverse().ToMatrix4().cast<float>(), fitness, rmse);
}

std::vector<double> TargetRegistrationErrors(const std::vector<Eigen::Vector3d>& targets_in_ct,
                                             const Rigid3d& estimate, const Rigid3d& truth) {
  std::vector<double> e;
  e.reserve(targets_in_ct.size());
  for (const auto& p : targets_in_ct) e.push_back((estimate * p - truth * p).norm());
  return e;
}

}  // namespace tp
