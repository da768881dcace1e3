// Writes the generated part of the seed corpora (fuzz/corpus/<name>/gen_*) with the project's own
// writers, so every seed is a well-formed input of today's format:
//   tp_fuzz_make_seeds OUT_DIR     (OUT_DIR/<name>/gen_*; `make fuzz-seeds` runs it on fuzz/corpus)
// Deterministic: fixed seeds, fixed sizes (a few hundred bytes to a few KB each).
#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "acquisition/point_region.h"
#include "calib/rig.h"
#include "core/yaml.h"
#include "datasets/dataset_io.h"
#include "fuzz/fuzz_targets.h"
#include "fuzz/region_sample.h"
#include "transport/region_codec.h"
#include "transport/synthetic_regions.h"
#include "transport/synthetic_rig.h"

namespace fs = std::filesystem;
namespace tpt = tp::transport;

namespace {

void WriteBytes(const fs::path& path, const std::vector<uint8_t>& bytes) {
  fs::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  if (!out.good()) throw std::runtime_error(path.string() + ": write error");
}

void WriteText(const fs::path& path, const std::string& text) {
  WriteBytes(path, std::vector<uint8_t>(text.begin(), text.end()));
}

void RegionSeeds(const fs::path& out) {
  const tpt::Codec codecs[] = {tpt::Codec::kRaw, tpt::Codec::kQuantZstd, tpt::Codec::kQuantLz4,
                               tpt::Codec::kQuantNone};
  tpt::CodecScratch scratch;
  int k = 0;
  for (const tpt::Codec codec : codecs) {
    for (const int num_points : {1, 24, 150}) {
      tpt::SyntheticRegionOptions ro;
      ro.num_points = num_points;
      ro.seed = 7 + k;
      const tp::acq::PointRegion region = tpt::MakeSyntheticRegion("t0", 3 + k, 10 + k, ro);
      tpt::CodecOptions co;
      co.codec = codec;
      tpt::EncodedHeader header;
      std::vector<uint8_t> payload;
      tpt::EncodeRegion(region, co, &header, &payload, &scratch);
      tp::fuzz::RegionSampleMeta meta;
      meta.background = (k % 3) == 2;
      meta.capture_wall_ns = 1'700'000'000'000'000'000 + k;
      meta.write_wall_ns = meta.capture_wall_ns + 5'000'000;
      meta.take_wall_ns = meta.write_wall_ns + 1'000'000;
      meta.frame_index = region.frame_index;
      meta.region_id = region.region_id;
      const std::string name =
          "gen_" + std::string(tpt::CodecName(codec)) + "_" + std::to_string(num_points) + ".bin";
      const std::vector<uint8_t> sample = tp::fuzz::MakeRegionSample(header, payload, meta);
      WriteBytes(out / "region_decode" / name, sample);
      WriteBytes(out / "station_sample" / name, sample);
      ++k;
    }
  }
}

void TextSeeds(const fs::path& out) {
  const tp::Rig rig = tpt::MakeSyntheticRig("fuzz_rig", {"t0"});
  WriteText(out / "rig_yaml" / "gen_synthetic_rig.yaml", tp::RigToYaml(rig));
  const tp::RigCamera& cam = rig.cameras().front();
  WriteText(out / "camera_info" / "gen_camera_info.yaml",
            tp::CameraInfoToYaml(cam.name, cam.camera));

  const fs::path tmp = fs::temp_directory_path() / "tp_fuzz_make_seeds";
  fs::create_directories(tmp);
  tp::DatasetInfo info;
  info.name = "fuzz";
  info.fps = 30;
  info.num_frames = 3;
  info.cameras = {"cam0", "cam1"};
  info.has_depth = true;
  info.objects = {{1, "dock"}, {2, "laptop"}};
  info.pose_streams = {"world_from_laptop"};
  info.description = "seed for the dataset.yaml fuzzer";
  tp::WriteDatasetInfo(info, (tmp / "dataset.yaml").string());
  WriteText(out / "dataset_yaml" / "gen_dataset.yaml",
            tp::ReadTextFile((tmp / "dataset.yaml").string()));

  WriteText(out / "timestamps" / "gen_timestamps.txt",
            "# frame_index timestamp_s\n0 0\n1 0.033333333333333333\n2 0.066666666666666666\n");

  tp::PoseStream poses;
  poses.name = "world_from_laptop";
  for (int i = 0; i < 3; ++i) {
    tp::TimedPose p;
    p.frame_index = i;
    p.timestamp_s = i / 30.0;
    p.pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitZ()));
    p.pose.translation = Eigen::Vector3d(0.1 * i, -0.2, 0.75);
    poses.poses.push_back(p);
  }
  tp::WritePoseStream((tmp / "poses.txt").string(), poses);
  WriteText(out / "pose_stream" / "gen_world_from_laptop.txt",
            tp::ReadTextFile((tmp / "poses.txt").string()));

  cv::Mat depth(3, 4, CV_32FC1);
  for (int r = 0; r < depth.rows; ++r)
    for (int c = 0; c < depth.cols; ++c) depth.at<float>(r, c) = 1.0f + 0.25f * r + 0.01f * c;
  tp::WritePfm((tmp / "d.pfm").string(), depth);
  WriteText(out / "pfm" / "gen_4x3_little.pfm", tp::ReadTextFile((tmp / "d.pfm").string()));

  std::vector<Eigen::Vector3f> points = {{0, 0, 1}, {0.5f, -0.25f, 2}, {1, 1, 3}};
  std::vector<tp::acq::Rgb8> colors = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}};
  tp::acq::WritePly((tmp / "p.ply").string(), points, colors);
  WriteText(out / "ply" / "gen_binary.ply", tp::ReadTextFile((tmp / "p.ply").string()));
  fs::remove_all(tmp);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: tp_fuzz_make_seeds OUT_DIR\n";
    return 2;
  }
  try {
    RegionSeeds(argv[1]);
    TextSeeds(argv[1]);
  } catch (const std::exception& e) {
    std::cerr << "tp_fuzz_make_seeds: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
