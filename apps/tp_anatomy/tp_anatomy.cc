// tp_anatomy: skin and bone surfaces from a CT volume (issue 16 part 1).
//
//   tp_anatomy --volume head.mha --out out/anatomy            # skin.ply, bone.ply
//   tp_anatomy --volume head.nii.gz --out o --format obj --skin-iso -300 --bone-iso 250 --json
//
// Reads MetaImage (.mha/.mhd), NIfTI (.nii/.nii.gz), NRRD (.nrrd/.nhdr) or a DICOM series (a
// folder) with VTK's readers; extracts each iso-surface (vtkFlyingEdges3D), keeps the largest
// connected piece, decimates it to the triangle budget (vtkQuadricDecimation) and smooths it
// without shrinking (vtkWindowedSincPolyDataFilter). Meshes are written in the CT frame, in metres.
// Prints the timings and triangle counts (--json: the JSON on stdout; always OUT/anatomy.json).
// Exit codes: 0 ok, 2 usage, 3 bad input (the message names the file and the field).
#include <chrono>
#include <cstdio>
#include <string>

#include "anatomy/ct_volume.h"
#include "anatomy/iso_surface.h"
#include "anatomy/surface_mesh.h"
#include "core/cli.h"
#include "core/json.h"

namespace {

tp::Json ReportJson(const tp::IsoSurfaceReport& r, const tp::IsoSurfaceOptions& o,
                    const tp::SurfaceMesh& mesh, const std::string& file) {
  tp::Json j;
  j["iso_value"] = o.iso_value;
  j["file"] = file;
  j["pieces"] = r.pieces;
  j["triangles"] = {{"iso", r.triangles_iso},
                    {"largest_piece", r.triangles_largest},
                    {"budget", o.max_triangles},
                    {"final", r.triangles_final}};
  j["vertices"] = mesh.vertices.size();
  j["time_s"] = {{"iso", r.iso_s},
                 {"connectivity", r.connectivity_s},
                 {"decimation", r.decimation_s},
                 {"smoothing", r.smoothing_s},
                 {"total", r.total_s}};
  const Eigen::Vector3d lo = mesh.BoundsMin(), hi = mesh.BoundsMax();
  j["bounds_min_m"] = {lo.x(), lo.y(), lo.z()};
  j["bounds_max_m"] = {hi.x(), hi.y(), hi.z()};
  j["area_m2"] = mesh.Area();
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  std::string volume_path, out = "out/anatomy", format = "ply";
  double skin_iso = -400, bone_iso = 300;
  int max_triangles = 100000, smoothing = 15;
  bool json_stdout = false;
  tp::ArgParser args("tp_anatomy", "Skin and bone surfaces from a CT volume (VTK), in metres.");
  args.AddString("--volume", &volume_path, "PATH",
                 ".mha/.mhd, .nii/.nii.gz, .nrrd/.nhdr, or a folder with one DICOM series");
  args.AddString("--out", &out, "DIR", "output folder (skin.FORMAT, bone.FORMAT, anatomy.json)");
  args.AddString("--format", &format, "ply|obj", "mesh format");
  args.AddDouble("--skin-iso", &skin_iso, "HU", "skin iso-value");
  args.AddDouble("--bone-iso", &bone_iso, "HU", "bone iso-value");
  args.AddInt("--max-triangles", &max_triangles, "N", "triangle budget per surface (0: none)");
  args.AddInt("--smoothing", &smoothing, "N", "windowed-sinc iterations (0: none)");
  args.AddFlag("--json", &json_stdout, "print the JSON report on stdout");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  if (volume_path.empty()) {
    std::fprintf(stderr, "tp_anatomy: --volume is required\n%s", args.Usage().c_str());
    return tp::kExitUsage;
  }
  if (format != "ply" && format != "obj") {
    std::fprintf(stderr, "tp_anatomy: --format must be ply or obj, got '%s'\n", format.c_str());
    return tp::kExitUsage;
  }
  return tp::RunWithExitCodes("tp_anatomy", [&]() {
    const auto t0 = std::chrono::steady_clock::now();
    const tp::CtVolume ct = tp::ReadCtVolume(volume_path);
    const double read_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    tp::Json report;
    report["volume"] = volume_path;
    report["dims"] = {ct.dims.x(), ct.dims.y(), ct.dims.z()};
    report["spacing_m"] = {ct.spacing_m.x(), ct.spacing_m.y(), ct.spacing_m.z()};
    report["origin_m"] = {ct.origin_m.x(), ct.origin_m.y(), ct.origin_m.z()};
    report["read_s"] = read_s;
    std::printf("%s: %d x %d x %d voxels, %.4f x %.4f x %.4f mm, read in %.3f s\n",
                volume_path.c_str(), ct.dims.x(), ct.dims.y(), ct.dims.z(), ct.spacing_m.x() * 1e3,
                ct.spacing_m.y() * 1e3, ct.spacing_m.z() * 1e3, read_s);
    for (const auto& [name, iso] : {std::pair<std::string, double>{"skin", skin_iso},
                                    std::pair<std::string, double>{"bone", bone_iso}}) {
      tp::IsoSurfaceOptions o;
      o.name = name;
      o.iso_value = iso;
      o.max_triangles = max_triangles;
      o.smoothing_iterations = smoothing;
      tp::IsoSurfaceReport r;
      const tp::SurfaceMesh mesh = tp::ExtractIsoSurface(ct, o, &r);
      const std::string file = out + "/" + name + "." + format;
      tp::WriteMesh(mesh, file);
      report[name] = ReportJson(r, o, mesh, file);
      std::printf(
          "%s at %g HU: %d triangles (%d pieces), largest piece %d, final %d (budget %d); "
          "iso %.3f s, connectivity %.3f s, decimation %.3f s, smoothing %.3f s, total %.3f s "
          "-> %s\n",
          name.c_str(), iso, r.triangles_iso, r.pieces, r.triangles_largest, r.triangles_final,
          max_triangles, r.iso_s, r.connectivity_s, r.decimation_s, r.smoothing_s, r.total_s,
          file.c_str());
    }
    tp::WriteJsonFile(out + "/anatomy.json", report);
    if (json_stdout) std::printf("%s\n", tp::DumpJson(report).c_str());
    return tp::kExitOk;
  });
}
