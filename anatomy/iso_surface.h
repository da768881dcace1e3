// Tissue surfaces from a CT volume with VTK: iso-surface (vtkFlyingEdges3D), the largest connected
// piece (vtkPolyDataConnectivityFilter), decimation to a triangle budget (vtkDecimatePro or
// vtkQuadricDecimation) and smoothing without shrinking (vtkWindowedSincPolyDataFilter, Taubin et
// al. 1996's windowed-sinc low-pass filter, whose pass band keeps the surface's size, unlike
// Laplacian smoothing).
//
// The surface is returned in the CT frame of ct_volume.h, in metres.
#pragma once

#include <string>

#include "anatomy/ct_volume.h"
#include "anatomy/surface_mesh.h"

namespace tp {

// vtkDecimatePro (Schroeder et al. 1992, vertex removal; about 10x faster here) or
// vtkQuadricDecimation (Garland and Heckbert 1997, edge collapse with quadric error; smoother,
// but 13 s for the head CT's skin on this machine and it may stop short of the budget).
enum class Decimation { kPro, kQuadric };

struct IsoSurfaceOptions {
  double iso_value = -400;     // in the volume's units (HU: skin about -400, bone about 300)
  bool largest_piece = true;   // keep only the largest connected piece (drops a headrest)
  int max_triangles = 100000;  // decimation budget; 0 = no decimation
  Decimation decimation = Decimation::kPro;
  int smoothing_iterations = 15;  // windowed-sinc iterations; 0 = no smoothing
  double pass_band = 0.1;         // windowed-sinc pass band (0, 2): lower smooths more
  std::string name = "surface";   // for messages ("skin", "bone")
  // Throws tp::InputError naming the field: max_triangles < 0, smoothing_iterations < 0,
  // pass_band outside (0, 2), iso_value not finite.
  void Check() const;
};

struct IsoSurfaceReport {
  int triangles_iso = 0;      // from the iso-surface
  int triangles_largest = 0;  // after keeping the largest piece
  int triangles_final = 0;    // after decimation and smoothing
  int pieces = 0;             // connected pieces of the iso-surface
  double iso_s = 0, connectivity_s = 0, decimation_s = 0, smoothing_s = 0, total_s = 0;
};

// Throws tp::InputError naming volume.source, options.name and the iso-value when the volume has
// no surface there (every voxel on one side of it), and for a bad volume (CtVolume::Check).
SurfaceMesh ExtractIsoSurface(const CtVolume& volume, const IsoSurfaceOptions& options,
                              IsoSurfaceReport* report = nullptr);

}  // namespace tp
