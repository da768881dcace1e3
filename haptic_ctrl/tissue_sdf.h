// A signed distance grid of one tissue surface, for the 1 kHz layered tissue contact
// (haptic_ctrl/tissue_contact.h; issue 16 part 4).
//
// WHY A GRID (and not FCL's mesh distance): a probe inside a tissue layer needs its depth below the
// surface at every tick. A dense grid of signed distances, precomputed once from the CT's voxels,
// answers in O(1) (8 samples, trilinear) whatever the mesh size, never allocates, and is defined
// inside the solid, where a triangle-mesh distance (collision_model.h) has no sign. The interior
// comes only from the CT, so the grid is built from the CT's own classification of voxels.
//
// GRID. Sample (i, j, k) lies at p = origin + direction * (spacing .* (i, j, k)) in the model frame
// (the CT frame for anatomy; metres), values i fastest. phi > 0 outside the tissue, < 0 inside.
// Between samples phi is trilinear; its gradient is the exact gradient of that interpolant, so the
// force field K (r - phi) grad(phi) of a sphere probe is conservative (the gradient of
// -1/2 K (r - phi)^2): the passivity observer's reference energy is exact for it.
//
// CONSTRUCTION (SignedDistanceFromVolume), from a scalar volume and an iso-value (inside: value >=
// iso, as the iso-surface of anatomy/iso_surface.h): the voxels with a face neighbour across the
// iso-value are seeds, each with its own surface point by one Newton step along the values'
// gradient, (iso - v) grad(v) / |grad(v)|^2 (sub-voxel: the same linear interpolation marching
// cubes uses); an exact Euclidean distance transform of the seed centres (Felzenszwalb &
// Huttenlocher, "Distance transforms of sampled functions", Theory of Computing 2012: separable
// lower envelopes of parabolas, O(N), anisotropic spacing, here carrying the nearest seed's index)
// gives every voxel its nearest seed, and phi = -+|p - surface point of that seed|. The field is
// then smoothed with one binomial filter [1 4 6 4 1] / 16 along each axis (a Gaussian of sigma = 1
// voxel) so that its gradient has no kinks where the nearest seed changes; the zero level moves by
// about sigma^2 / R for a surface of curvature radius R (0.03 mm for R = 32 mm at 1 mm voxels).
// Error against the true surface: well under a voxel (the tests measure it on a sphere).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace tp::haptic {

struct SignedDistanceGrid {
  std::string name;                                         // for messages ("skin", "bone")
  Eigen::Vector3i dims = Eigen::Vector3i::Zero();           // samples along i, j, k, each >= 2
  Eigen::Vector3d spacing = Eigen::Vector3d::Ones();        // m, all > 0
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();         // sample (0,0,0), model frame
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();  // columns: index axes (a rotation)
  std::vector<float> phi;                                   // m, dims.prod() values, i fastest

  // Throws tp::InputError naming `context`, `name` and the field: dims < 2, spacing not > 0,
  // phi.size() != dims.prod(), non-finite phi, a direction that is not a rotation.
  void Check(const std::string& context) const;

  // phi at the model-frame point x (trilinear) and its gradient (model frame). Returns false, phi
  // and grad untouched, when x is outside the grid's box (callers treat it as free space: the grid
  // must cover the tissue with a margin of at least the probe radius). noexcept, no allocation.
  bool Sample(const Eigen::Vector3d& x, double* phi, Eigen::Vector3d* grad) const noexcept;

  std::size_t NumSamples() const {
    return static_cast<std::size_t>(dims.x()) * dims.y() * dims.z();
  }
};

// Builds the grid of the surface value = iso of a scalar volume (the grid's layout and geometry;
// NaN counts as outside). Throws tp::InputError naming `name` when the geometry is bad, the
// volume's size differs from dims.prod(), iso is not finite, or no voxel / every voxel is at or
// above iso (no surface).
SignedDistanceGrid SignedDistanceFromVolume(const Eigen::Vector3i& dims,
                                            const Eigen::Vector3d& spacing,
                                            const Eigen::Vector3d& origin,
                                            const Eigen::Matrix3d& direction,
                                            const std::vector<float>& values, double iso,
                                            const std::string& name);

}  // namespace tp::haptic
