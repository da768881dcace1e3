// tp_calibrate report: the calibration report of a rig on a dataset's images.
//
//   tp_calibrate report --rig RIG.yaml --dataset DIR --out DIR [--frames N] [--first F] [--json]
//
// For each triple of RIG.yaml, the reference image is matched (SIFT) with each partner image; both
// are rectified from the rig and the residual across the baseline of the matches is reported
// (median, 90th percentile), with their Sampson distance to the rig's epipolar geometry. When the
// dataset has depth, its own rig.yaml is taken as the reference and the depth reprojection error of
// RIG.yaml is reported per camera (calib/calib_report.h). Writes OUT/report.txt, OUT/report.json
// and OUT/report.png; prints the text (the JSON with --json) on stdout. Exit codes: 0 ok, 1
// failure, 2 usage, 3 bad input.
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "apps/tp_calibrate/commands.h"
#include "calib/calib_report.h"
#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/yaml.h"
#include "datasets/dataset_io.h"

namespace fs = std::filesystem;

namespace tp {

int RunReportCommand(int argc, char** argv) {
  std::string rig_path, dataset, out_dir;
  int frames = 1, first = 0;
  bool json = false, no_reprojection = false;
  CalibReportOptions options;
  ArgParser args(
      "tp_calibrate report",
      "The calibration report of a rig: rectified cross-baseline residuals and epipolar (Sampson)\n"
      "distances of feature matches per triple pair and camera, and, on a dataset with depth, the "
      "depth\n"
      "reprojection error against the dataset's own rig.");
  args.AddString("--rig", &rig_path, "YAML", "the rig to report on (required)");
  args.AddString("--dataset", &dataset, "DIR",
                 "project-format dataset with images of the rig's cameras (required)");
  args.AddString("--out", &out_dir, "DIR",
                 "folder for report.txt, report.json, report.png (required)");
  args.AddInt("--frames", &frames, "N", "frames to use (default 1)");
  args.AddInt("--first", &first, "F", "first frame (default 0)");
  args.AddInt("--max-features", &options.max_features, "N", "SIFT features per image");
  args.AddInt("--depth-stride", &options.depth_stride, "N", "depth reprojection: every n-th pixel");
  args.AddFlag("--no-reprojection", &no_reprojection,
               "skip the depth reprojection even if the dataset has depth");
  args.AddFlag("--json", &json, "print the JSON on stdout");
  if (int code = args.Parse(argc, argv); code >= 0) return code;
  if (rig_path.empty() || dataset.empty() || out_dir.empty()) {
    std::fprintf(stderr,
                 "tp_calibrate report: --rig, --dataset and --out are required (see --help)\n");
    return kExitUsage;
  }
  if (frames < 1 || first < 0) {
    std::fprintf(stderr,
                 "tp_calibrate report: --frames must be >= 1 and --first >= 0 (see --help)\n");
    return kExitUsage;
  }
  return RunWithExitCodes("tp_calibrate report", [&]() -> int {
    const Rig rig = ReadRig(rig_path);
    const DatasetReader reader(dataset);
    TP_THROW_UNLESS(first < reader.num_frames(), "dataset '" << dataset << "' has "
                                                             << reader.num_frames()
                                                             << " frames, --first is " << first);
    const bool depth = reader.info().has_depth && !no_reprojection;
    std::vector<ReportFrame> report_frames;
    for (int64_t i = first; i < std::min<int64_t>(reader.num_frames(), first + frames); ++i) {
      FrameSet fs_in;
      DatasetReadOptions ro;
      ro.depth = depth;
      reader.Read(i, ro, &fs_in);
      ReportFrame rf;
      for (const Frame& f : fs_in.frames) {
        rf.images[f.camera_name] = f.image;
        if (!f.depth.empty()) rf.depths[f.camera_name] = f.depth;
      }
      report_frames.push_back(std::move(rf));
    }
    const CalibrationReport report =
        BuildCalibrationReport(rig, report_frames, depth ? &reader.rig() : nullptr, options);
    fs::create_directories(out_dir);
    const std::string text = CalibrationReportToText(report);
    const Json js = CalibrationReportToJson(report);
    WriteTextFile((fs::path(out_dir) / "report.txt").string(), text);
    WriteJsonFile((fs::path(out_dir) / "report.json").string(), js);
    const std::string png = (fs::path(out_dir) / "report.png").string();
    TP_THROW_UNLESS(cv::imwrite(png, DrawCalibrationReport(report)),
                    "cannot write '" << png << "'");
    if (json) {
      std::printf("%s\n", DumpJson(js).c_str());
    } else {
      std::fputs(text.c_str(), stdout);
      std::printf("report: wrote %s/report.{txt,json,png}\n", out_dir.c_str());
    }
    return kExitOk;
  });
}

}  // namespace tp
