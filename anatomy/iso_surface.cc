#include "anatomy/iso_surface.h"

#include <vtkCellArray.h>
#include <vtkCleanPolyData.h>
#include <vtkDecimatePro.h>
#include <vtkFloatArray.h>
#include <vtkFlyingEdges3D.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataConnectivityFilter.h>
#include <vtkQuadricDecimation.h>
#include <vtkSmartPointer.h>
#include <vtkTriangleFilter.h>
#include <vtkWindowedSincPolyDataFilter.h>

#include <Eigen/LU>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/check.h"

namespace tp {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int NumTriangles(vtkPolyData* p) { return static_cast<int>(p->GetNumberOfPolys()); }

}  // namespace

void IsoSurfaceOptions::Check() const {
  TP_THROW_UNLESS(std::isfinite(iso_value), name << ": iso_value must be finite");
  TP_THROW_UNLESS(max_triangles >= 0, name << ": max_triangles " << max_triangles << " < 0");
  TP_THROW_UNLESS(smoothing_iterations >= 0,
                  name << ": smoothing_iterations " << smoothing_iterations << " < 0");
  TP_THROW_UNLESS(pass_band > 0 && pass_band < 2,
                  name << ": pass_band " << pass_band << " outside (0, 2)");
}

SurfaceMesh ExtractIsoSurface(const CtVolume& volume, const IsoSurfaceOptions& options,
                              IsoSurfaceReport* report) {
  options.Check();
  volume.Check();
  const std::string what = volume.source.empty() ? std::string("volume") : volume.source;
  const auto [min_it, max_it] = std::minmax_element(volume.values.begin(), volume.values.end());
  TP_THROW_UNLESS(*min_it<options.iso_value&& * max_it> options.iso_value,
                  what << ": no " << options.name << " surface at iso-value " << options.iso_value
                       << " (the volume's values are " << *min_it << " .. " << *max_it << ")");
  IsoSurfaceReport rep;
  const auto t_start = std::chrono::steady_clock::now();

  // The image in index units scaled by the spacing (mm-free: metres), origin 0; the CT frame's
  // origin and direction are applied to the vertices at the end.
  vtkNew<vtkImageData> image;
  image->SetDimensions(volume.dims.x(), volume.dims.y(), volume.dims.z());
  image->SetSpacing(volume.spacing_m.x(), volume.spacing_m.y(), volume.spacing_m.z());
  image->SetOrigin(0, 0, 0);
  vtkNew<vtkFloatArray> scalars;
  scalars->SetArray(const_cast<float*>(volume.values.data()),
                    static_cast<vtkIdType>(volume.values.size()), /*save=*/1);
  image->GetPointData()->SetScalars(scalars);

  auto t0 = std::chrono::steady_clock::now();
  vtkNew<vtkFlyingEdges3D> iso;
  iso->SetInputData(image);
  iso->SetValue(0, options.iso_value);
  iso->ComputeNormalsOff();
  iso->ComputeGradientsOff();
  iso->ComputeScalarsOff();
  iso->Update();
  vtkSmartPointer<vtkPolyData> surface = iso->GetOutput();
  rep.triangles_iso = NumTriangles(surface);
  rep.iso_s = SecondsSince(t0);
  TP_THROW_UNLESS(rep.triangles_iso > 0,
                  what << ": no " << options.name << " surface at iso-value " << options.iso_value);

  t0 = std::chrono::steady_clock::now();
  if (options.largest_piece) {
    vtkNew<vtkPolyDataConnectivityFilter> connectivity;
    connectivity->SetInputData(surface);
    connectivity->SetExtractionModeToLargestRegion();
    connectivity->Update();
    rep.pieces = connectivity->GetNumberOfExtractedRegions();
    vtkNew<vtkCleanPolyData> clean;  // drops the points of the other pieces
    clean->SetInputConnection(connectivity->GetOutputPort());
    clean->PointMergingOff();
    clean->Update();
    surface = clean->GetOutput();
  }
  rep.triangles_largest = NumTriangles(surface);
  rep.connectivity_s = SecondsSince(t0);

  t0 = std::chrono::steady_clock::now();
  if (options.max_triangles > 0 && rep.triangles_largest > options.max_triangles) {
    const double reduction =
        1.0 - static_cast<double>(options.max_triangles) / rep.triangles_largest;
    if (options.decimation == Decimation::kQuadric) {
      vtkNew<vtkQuadricDecimation> decimate;
      decimate->SetInputData(surface);
      decimate->SetTargetReduction(reduction);
      decimate->VolumePreservationOn();
      decimate->Update();
      surface = decimate->GetOutput();
    } else {
      vtkNew<vtkDecimatePro> decimate;
      decimate->SetInputData(surface);
      decimate->SetTargetReduction(reduction);
      decimate->PreserveTopologyOff();  // else the budget is often not reached
      decimate->SplittingOn();
      decimate->BoundaryVertexDeletionOn();
      decimate->SetMaximumError(VTK_DOUBLE_MAX);
      decimate->Update();
      surface = decimate->GetOutput();
    }
  }
  rep.decimation_s = SecondsSince(t0);

  t0 = std::chrono::steady_clock::now();
  if (options.smoothing_iterations > 0) {
    vtkNew<vtkWindowedSincPolyDataFilter> smooth;
    smooth->SetInputData(surface);
    smooth->SetNumberOfIterations(options.smoothing_iterations);
    smooth->SetPassBand(options.pass_band);
    smooth->NormalizeCoordinatesOn();  // the pass band then means the same at any scale
    smooth->BoundarySmoothingOff();    // the open edges where the volume ends stay put
    smooth->FeatureEdgeSmoothingOff();
    smooth->NonManifoldSmoothingOn();
    smooth->Update();
    surface = smooth->GetOutput();
  }
  vtkNew<vtkTriangleFilter> triangles;
  triangles->SetInputData(surface);
  triangles->PassVertsOff();
  triangles->PassLinesOff();
  triangles->Update();
  surface = triangles->GetOutput();
  rep.smoothing_s = SecondsSince(t0);

  SurfaceMesh mesh;
  vtkPoints* points = surface->GetPoints();
  const vtkIdType n_points = points != nullptr ? points->GetNumberOfPoints() : 0;
  mesh.vertices.reserve(static_cast<std::size_t>(n_points));
  for (vtkIdType i = 0; i < n_points; ++i) {
    double p[3];
    points->GetPoint(i, p);
    // p = spacing .* index, so the CT frame is origin + direction * p.
    mesh.vertices.push_back(volume.origin_m + volume.direction * Eigen::Vector3d(p[0], p[1], p[2]));
  }
  // A direction with det -1 mirrors the surface: flip the winding to keep it outward.
  const bool mirrored = volume.direction.determinant() < 0;
  vtkCellArray* polys = surface->GetPolys();
  mesh.triangles.reserve(static_cast<std::size_t>(polys->GetNumberOfCells()));
  vtkNew<vtkIdList> ids;
  for (polys->InitTraversal(); polys->GetNextCell(ids);) {
    if (ids->GetNumberOfIds() != 3) continue;
    Eigen::Vector3i t(static_cast<int>(ids->GetId(0)), static_cast<int>(ids->GetId(1)),
                      static_cast<int>(ids->GetId(2)));
    if (mirrored) std::swap(t[1], t[2]);
    mesh.triangles.push_back(t);
  }
  rep.triangles_final = static_cast<int>(mesh.triangles.size());
  rep.total_s = SecondsSince(t_start);
  TP_THROW_UNLESS(!mesh.triangles.empty(), what << ": no " << options.name
                                                << " surface left at iso-value "
                                                << options.iso_value);
  if (report != nullptr) *report = rep;
  return mesh;
}

}  // namespace tp
