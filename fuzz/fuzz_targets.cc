#include "fuzz/fuzz_targets.h"

#include <cstring>
#include <string>

#include "acquisition/point_region.h"
#include "calib/rig.h"
#include "core/check.h"
#include "datasets/dataset_io.h"
#include "datasets/synthetic/scene.h"
#include "fuzz/region_sample.h"
#include "local_station/scene_model.h"
#include "local_station/site.h"
#include "transport/region_codec.h"
#include "transport/region_subscriber.h"

namespace tp::fuzz {
namespace {

template <typename T>
T Load(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

struct RegionSample {
  transport::EncodedHeader header;
  bool background = false;
  bool other_frame = false;
  int64_t capture_wall_ns = 0, write_wall_ns = 0, take_wall_ns = 0;
  int64_t frame_index = 0;
  uint32_t region_id = 0;
  const uint8_t* payload = nullptr;
  size_t payload_size = 0;
};

// False when the input is shorter than the header (nothing to decode).
bool SplitRegionSample(const uint8_t* data, size_t size, RegionSample* s) {
  if (size < kRegionSampleHeaderSize) return false;
  // Any byte is a codec id on the wire; DecodeRegion must reject the unknown ones.
  std::memcpy(&s->header.codec, data, 1);
  s->background = (data[1] & 1) != 0;
  s->other_frame = (data[1] & 2) != 0;
  s->header.resolution_m = Load<float>(data + 4);
  s->header.num_points = Load<uint32_t>(data + 8);
  s->header.raw_size = Load<uint32_t>(data + 12);
  for (int a = 0; a < 3; ++a) {
    s->header.box_min[a] = Load<float>(data + 16 + 4 * a);
    s->header.box_max[a] = Load<float>(data + 28 + 4 * a);
  }
  s->capture_wall_ns = Load<int64_t>(data + 40);
  s->write_wall_ns = Load<int64_t>(data + 48);
  s->take_wall_ns = Load<int64_t>(data + 56);
  s->frame_index = Load<int64_t>(data + 64);
  s->region_id = Load<uint32_t>(data + 72);
  s->payload = data + kRegionSampleHeaderSize;
  s->payload_size = size - kRegionSampleHeaderSize;
  return true;
}

std::string Text(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// Runs `parse`; the parser's clear error (InputError) is the expected outcome for bad input.
template <typename F>
int ExpectingInputError(F&& parse) {
  try {
    parse();
  } catch (const InputError&) {
  }
  return 0;
}

template <typename T>
void Store(const T& v, uint8_t* p) {
  std::memcpy(p, &v, sizeof(T));
}

}  // namespace

std::vector<uint8_t> MakeRegionSample(const transport::EncodedHeader& header,
                                      const std::vector<uint8_t>& payload,
                                      const RegionSampleMeta& meta) {
  std::vector<uint8_t> out(kRegionSampleHeaderSize, 0);
  uint8_t* d = out.data();
  std::memcpy(d, &header.codec, 1);
  d[1] = static_cast<uint8_t>((meta.background ? 1 : 0) | (meta.other_frame ? 2 : 0));
  Store(header.resolution_m, d + 4);
  Store(header.num_points, d + 8);
  Store(header.raw_size, d + 12);
  for (int a = 0; a < 3; ++a) {
    Store(header.box_min[a], d + 16 + 4 * a);
    Store(header.box_max[a], d + 28 + 4 * a);
  }
  Store(meta.capture_wall_ns, d + 40);
  Store(meta.write_wall_ns, d + 48);
  Store(meta.take_wall_ns, d + 56);
  Store(meta.frame_index, d + 64);
  Store(meta.region_id, d + 72);
  out.insert(out.end(), payload.begin(), payload.end());
  return out;
}

int FuzzRegionDecode(const uint8_t* data, size_t size) {
  RegionSample s;
  if (!SplitRegionSample(data, size, &s)) return 0;
  static transport::CodecScratch scratch;  // reused, as the subscriber does
  acq::PointRegion out;
  const transport::DecodeStatus status =
      transport::DecodeRegion(s.header, s.payload, s.payload_size, &out, &scratch);
  TP_CHECK(static_cast<int>(status) >= 0 && static_cast<int>(status) < transport::kNumDecodeStatus);
  if (status == transport::DecodeStatus::kOk) {
    TP_CHECK(out.points.size() == s.header.num_points && out.colors.size() == out.points.size());
  }
  return 0;
}

int FuzzStationSample(const uint8_t* data, size_t size) {
  RegionSample s;
  if (!SplitRegionSample(data, size, &s)) return 0;
  static transport::CodecScratch scratch;
  acq::PointRegion region;
  if (transport::DecodeRegion(s.header, s.payload, s.payload_size, &region, &scratch) !=
      transport::DecodeStatus::kOk)
    return 0;  // counted as rejected by the subscriber; nothing else happens
  region.source = "t0";
  region.region_id = s.region_id;
  region.frame_index = s.frame_index;
  region.capture_wall_ns = s.capture_wall_ns;
  region.frame_id = s.other_frame ? "camera" : "world";
  // What RegionSubscriber::Poll does with the sample's times, then the station's checks.
  transport::RegionInfo info;
  transport::FillRegionTimes(s.capture_wall_ns, s.write_wall_ns, s.take_wall_ns, &info);
  station::ArrivalInfo arrival;
  arrival.received_s = 1.0;
  arrival.wire_latency_s = info.latency_s;
  arrival.capture_to_take_s = info.capture_to_take_s();
  station::SceneModel model;
  const station::UpdateVerdict verdict =
      s.background ? model.UpdateBackground(region, arrival) : model.UpdateRegion(region, arrival);
  if (verdict == station::UpdateVerdict::kAccepted && !s.background) {
    region.frame_index = s.frame_index - (s.frame_index > INT64_MIN ? 1 : 0);
    model.UpdateRegion(region, arrival);  // older (stale) or equal
    model.RemoveRegion(region.source, region.region_id, s.frame_index);
  }
  station::PiecesSnapshot pieces;
  model.PiecesIfNewer(0, &pieces);
  station::SceneSnapshot snapshot;
  model.SnapshotIfNewer(0, &snapshot);
  return 0;
}

int FuzzRigYaml(const uint8_t* data, size_t size) {
  return ExpectingInputError([&] { ParseRig(Text(data, size), "fuzz_rig.yaml"); });
}

int FuzzCameraInfo(const uint8_t* data, size_t size) {
  return ExpectingInputError([&] {
    std::string name;
    ParseCameraInfo(Text(data, size), "fuzz_camera_info.yaml", &name);
  });
}

int FuzzDatasetYaml(const uint8_t* data, size_t size) {
  return ExpectingInputError([&] { ParseDatasetInfo(Text(data, size), "fuzz_dataset.yaml"); });
}

int FuzzTimestamps(const uint8_t* data, size_t size) {
  return ExpectingInputError([&] { ParseTimestamps(Text(data, size), "fuzz_timestamps.txt"); });
}

int FuzzPoseStream(const uint8_t* data, size_t size) {
  return ExpectingInputError([&] { ParsePoseStream(Text(data, size), "fuzz_a_from_b.txt"); });
}

int FuzzPfm(const uint8_t* data, size_t size) {
  return ExpectingInputError([&] { ParsePfm(Text(data, size), "fuzz.pfm"); });
}

int FuzzPly(const uint8_t* data, size_t size) {
  return ExpectingInputError([&] {
    std::vector<Eigen::Vector3f> points;
    std::vector<acq::Rgb8> colors;
    acq::ParsePly(Text(data, size), "fuzz.ply", &points, &colors);
  });
}

int FuzzScene(const uint8_t* data, size_t size) {
  return ExpectingInputError([&] { ParseScene(Text(data, size), "fuzz_scene.yaml"); });
}

int FuzzSite(const uint8_t* data, size_t size) {
  // Relative paths resolve against the shipped site folder, so the seed's references exist.
  return ExpectingInputError(
      [&] { station::ParseSite(Text(data, size), "fuzz_site.yaml", TP_SITE_DIR); });
}

const std::vector<NamedTarget>& AllTargets() {
  static const std::vector<NamedTarget> targets = {
      {"region_decode", FuzzRegionDecode, "transport/region_codec.cc:DecodeRegion"},
      {"station_sample", FuzzStationSample,
       "transport/region_codec.cc:DecodeRegion, transport/region_subscriber.cc:FillRegionTimes, "
       "local_station/scene_model.cc:SceneModel::UpdateRegion/UpdateBackground"},
      {"rig_yaml", FuzzRigYaml, "calib/rig.cc:ParseRig"},
      {"camera_info", FuzzCameraInfo, "calib/rig.cc:ParseCameraInfo"},
      {"dataset_yaml", FuzzDatasetYaml, "datasets/dataset_io.cc:ParseDatasetInfo"},
      {"timestamps", FuzzTimestamps, "datasets/dataset_io.cc:ParseTimestamps"},
      {"pose_stream", FuzzPoseStream, "datasets/dataset_io.cc:ParsePoseStream"},
      {"pfm", FuzzPfm, "datasets/dataset_io.cc:ParsePfm"},
      {"ply", FuzzPly, "acquisition/point_region.cc:ParsePly"},
      {"scene", FuzzScene, "datasets/synthetic/scene.cc:ParseScene"},
      {"site", FuzzSite, "local_station/site.cc:ParseSite"},
  };
  return targets;
}

}  // namespace tp::fuzz
