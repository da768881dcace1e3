// Rectification of a calibrated triple (reference camera + one or two partners) into one common
// rectified frame, so that one disparity search serves both baselines (trinocular multi-baseline
// matching after Mulligan, Isler and Daniilidis, IJCV 2002, and Okutomi and Kanade, PAMI 1993).
//
// All rectified images share one rotation R (rect_from_world) and one ideal pinhole K (square
// pixels, focal f, principal point (cx, cy)). The rectified x axis points along the first baseline
// (reference -> partner 0). Its z axis is, with three non-collinear centres, the normal of the
// plane of the three centres (Ayache and Hansen's trinocular rectification), and otherwise (two
// cameras, or three on a line) the mean optical axis made orthogonal to x. Every camera centre then
// lies in the rectified x-y plane of the reference, so a point at rectified depth Z that the
// reference sees at pixel p is seen by partner k at
//     p_k = p - d * shift_k,   d = f * |B_0| / Z,   shift_k = (B_k.x, B_k.y) / |B_0|
// where B_k is partner k's centre in the reference's rectified frame: shift_0 = (1, 0) exactly, and
// shift_1 is constant over the image (e.g. (0, -0.83) for an L whose second baseline points up and
// is 0.83 times the first). L-shaped, collinear and general non-parallel (verging) triples all
// reduce to this; the maps are computed once per rig.
//
// With integer_shift (the default) and three non-collinear centres, the rectified pinhole is
// made affine so that shift_1 is exactly (0, +-1): a vertical focal length fy = fx |B_0| / |B_1y|
// and a skew -fx B_1x / B_1y. Both pairs then step one whole pixel per unit of disparity, so the
// matcher needs no sub-pixel resampling of partner 1; the rectified height grows by fy / fx to keep
// the reference's field of view.
#pragma once

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <string>

#include "calib/rig.h"

namespace tp::acq {

struct RectifyOptions {
  // Rectified image size; 0 = the reference camera's size.
  int width = 0;
  int height = 0;
  // Rectified focal length relative to the mean of the reference's fx and fy.
  double focal_scale = 1.0;
  // The most the rectified z axis may deviate from each camera's optical axis (degrees). Beyond
  // it the rectified view would be too oblique (the centres' plane nearly contains the view).
  double max_tilt_deg = 50.0;
  // A baseline shorter than this (metres) is degenerate.
  double min_baseline_m = 1e-3;
  // Affine rectified pinhole that makes partner 1 step one pixel per disparity (see above), when
  // fy / fx stays within [1/max_aspect, max_aspect].
  bool integer_shift = true;
  double max_aspect = 2.0;
  void Check() const;  // throws tp::InputError naming the field
};

// The rectification of one triple: maps and the geometry that turns a disparity into a point.
// clang-tidy 14 reports `__i0`, the loop index of the implicit copy of an array member, as if it
// were declared here.
struct RectifiedTriple {  // NOLINT(bugprone-reserved-identifier)
  std::string name;       // the triple's name
  CameraId cameras[3];    // reference, partner 0, partner 1 (partner 1 invalid if binocular)
  std::string camera_names[3];
  cv::Size source_size[3];    // each camera's image size
  int num_partners = 2;       // 1 for a binocular "triple"
  int width = 0, height = 0;  // rectified image size
  // Rectified pinhole: u = fx x/z + skew y/z + cx, v = fy y/z + cy (fy = fx, skew = 0 unless
  // integer_shift made it affine).
  double fx = 0, fy = 0, skew = 0, cx = 0, cy = 0;
  Eigen::Matrix3d world_from_rect = Eigen::Matrix3d::Identity();  // rotation
  Eigen::Vector3d ref_center = Eigen::Vector3d::Zero();           // reference centre in world (m)
  double baseline0 = 0;                                           // |B_0| (m)
  Eigen::Vector2d shift[2] = {Eigen::Vector2d(1, 0), Eigen::Vector2d::Zero()};
  // Per image (0 = reference): remap maps (rectified pixel -> source pixel), CV_16SC2 + CV_16UC1 as
  // cv::convertMaps makes them, and the valid mask (255 where the rectified pixel sees the source).
  cv::Mat map1[3], map2[3], valid[3];
  // Float maps of the reference (for mapping masks and for the inverse direction in tests).
  cv::Mat ref_map_x, ref_map_y;

  // Depth (rectified z, metres) of disparity d > 0.
  double DepthFromDisparity(double d) const { return fx * baseline0 / d; }
  double DisparityFromDepth(double z) const { return fx * baseline0 / z; }
  // Pixel of a point in the rectified frame (z > 0), and the ray (z = 1) through a pixel.
  Eigen::Vector2d PixelOf(const Eigen::Vector3d& p_in_rect) const {
    return Eigen::Vector2d((fx * p_in_rect.x() + skew * p_in_rect.y()) / p_in_rect.z() + cx,
                           fy * p_in_rect.y() / p_in_rect.z() + cy);
  }
  Eigen::Vector3d RayOf(double u, double v) const {
    const double yn = (v - cy) / fy;
    return Eigen::Vector3d((u - cx - skew * yn) / fx, yn, 1.0);
  }
  // The world point seen at rectified reference pixel (u, v) with disparity d > 0.
  Eigen::Vector3d WorldPoint(double u, double v, double d) const;
  // Projects a world point into the rectified reference: pixel and disparity; false if behind.
  bool ProjectWorld(const Eigen::Vector3d& p_world, Eigen::Vector2d* pixel,
                    double* disparity) const;
};

// Computes the rectification of `triple` (throws InputError naming the triple and camera when a
// camera is not in the rig, a baseline is degenerate or the view would be too oblique).
RectifiedTriple RectifyTriple(const Rig& rig, const Triple& triple,
                              const RectifyOptions& options = {});
// Same for a two-camera "triple" (reference + partner 0).
RectifiedTriple RectifyPair(const Rig& rig, const std::string& reference,
                            const std::string& partner, const RectifyOptions& options = {});

// Remaps one camera image (k = 0 reference, 1 partner 0, 2 partner 1) into the rectified frame,
// bilinear; `out` is reused. Throws InputError naming the camera when the image size is wrong.
void RectifyImage(const RectifiedTriple& rect, int k, const cv::Mat& image, cv::Mat* out);
// Maps a mask of the reference camera's image into the rectified frame (nearest neighbour).
void RectifyReferenceMask(const RectifiedTriple& rect, const cv::Mat& mask, cv::Mat* out);

}  // namespace tp::acq
