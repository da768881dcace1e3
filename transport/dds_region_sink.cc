#include "transport/dds_region_sink.h"

#include <chrono>

#include "calib/rig.h"
#include "core/check.h"
#include "transport/qos_profiles.h"
#include "transport/wire.h"

namespace tp::transport {

DdsRegionSink::DdsRegionSink(DdsParticipant& participant, PublisherOptions options)
    : participant_(participant), options_(std::move(options)) {
  options_.Check();
  auto writer = [&](dds_entity_t topic, TopicKind kind, const char* name) {
    Qos q;
    ApplyProfile(kind, q.get());
    return DdsCheck(dds_create_writer(participant_.publisher(), topic, q.get(), nullptr),
                    std::string("dds_create_writer(") + name + ")");
  };
  regions_writer_ = writer(participant_.regions_topic(), TopicKind::kRegions, kRegionsTopic);
  removed_writer_ = writer(participant_.removed_topic(), TopicKind::kRemoved, kRemovedTopic);
  background_writer_ =
      writer(participant_.background_topic(), TopicKind::kBackground, kBackgroundTopic);
  rig_writer_ = writer(participant_.rig_topic(), TopicKind::kRig, kRigTopic);
  status_writer_ = writer(participant_.status_topic(), TopicKind::kStatus, kStatusTopic);
  if (!options_.node_name.empty()) {
    acq::NodeStatus s;
    s.source = options_.node_name;
    s.message = "starting";
    PublishStatus(s);
  }
}

DdsRegionSink::~DdsRegionSink() {
  // Deleting a writer unregisters its instances: readers see them NOT_ALIVE_NO_WRITERS at once.
  for (dds_entity_t w :
       {regions_writer_, removed_writer_, background_writer_, rig_writer_, status_writer_}) {
    if (w > 0) dds_delete(w);
  }
}

bool DdsRegionSink::Write(dds_entity_t writer, const void* sample, const char* what) {
  const dds_return_t rc = dds_write(writer, sample);
  if (rc == DDS_RETCODE_TIMEOUT) {
    ++stats_.drops;
    return false;
  }
  DdsCheck(rc, std::string("dds_write(") + what + ")");
  return true;
}

bool DdsRegionSink::WriteRegion(dds_entity_t writer, const acq::PointRegion& region,
                                bool* encode_failed) {
  EncodedHeader header;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    EncodeRegion(region, options_.codec, &header, &payload_, &scratch_);
  } catch (const InputError& e) {
    ++stats_.encode_errors;
    ++stats_.drops;
    stats_.last_error = e.what();
    *encode_failed = true;
    return false;
  }
  stats_.encode_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  tp_dds_Region sample{};
  FillRegionSample(region, header, payload_, &sample);
  if (!Write(writer, &sample, writer == regions_writer_ ? kRegionsTopic : kBackgroundTopic))
    return false;
  stats_.payload_bytes += static_cast<int64_t>(payload_.size());
  stats_.raw_bytes += static_cast<int64_t>(region.points.size() * kRawBytesPerPoint);
  return true;
}

void DdsRegionSink::PublishRig(const Rig& rig) {
  const std::string yaml = RigToYaml(rig);
  std::lock_guard<std::mutex> lock(mutex_);
  tp_dds_RigCalibration sample{};
  const std::string name = rig.name().empty() ? std::string("rig") : rig.name();
  sample.rig_name = CStr(name);
  sample.source = CStr(options_.node_name);
  sample.rig_yaml = CStr(yaml);
  if (Write(rig_writer_, &sample, kRigTopic)) ++stats_.rigs_written;
}

void DdsRegionSink::PublishBackground(const acq::PointRegion& background) {
  std::lock_guard<std::mutex> lock(mutex_);
  bool failed = false;
  if (WriteRegion(background_writer_, background, &failed)) ++stats_.backgrounds_written;
}

void DdsRegionSink::PublishRegions(const acq::RegionFrame& frame) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const acq::PointRegion& region : frame.regions) {
    bool failed = false;
    if (WriteRegion(regions_writer_, region, &failed)) ++stats_.regions_written;
  }
  for (uint32_t id : frame.removed) {
    tp_dds_RegionRemoved notice{};
    notice.source = CStr(frame.source);
    notice.region_id = id;
    notice.frame_index = frame.frame_index;
    notice.timestamp_s = frame.timestamp_s;
    notice.capture_wall_ns = frame.capture_wall_ns;
    if (Write(removed_writer_, &notice, kRemovedTopic)) ++stats_.removed_written;
    // Free the writer's instance of the region (its key: source, region id).
    tp_dds_Region key{};
    key.source = CStr(frame.source);
    key.region_id = id;
    key.frame_id = CStr(frame.source);
    const dds_return_t rc = dds_unregister_instance(regions_writer_, &key);
    if (rc != DDS_RETCODE_PRECONDITION_NOT_MET && rc != DDS_RETCODE_BAD_PARAMETER) {
      DdsCheck(rc, "dds_unregister_instance(tp_regions)");  // not-registered ids are fine
    }
  }
}

void DdsRegionSink::PublishStatus(const acq::NodeStatus& status) {
  std::lock_guard<std::mutex> lock(mutex_);
  tp_dds_NodeStatus sample{};
  FillStatusSample(status, &sample);
  if (Write(status_writer_, &sample, kStatusTopic)) ++stats_.statuses_written;
}

int64_t DdsRegionSink::drops() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_.drops;
}

PublisherStats DdsRegionSink::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace tp::transport
