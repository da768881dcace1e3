// DdsRegionSink: the acquisition node's RegionSink over Cyclone DDS (publishes tp_rig,
// tp_background, tp_regions, tp_region_removed and tp_status with the profiles of qos_profiles.h).
//
//   DdsOptions dds;                        // domain_id, partition, config (from
//   --domain/--partition) DdsParticipant participant(dds); PublisherOptions po; //
//   po.codec.resolution_m = 1e-3; po.node_name = "t0"; DdsRegionSink sink(participant, po);
//   sink.PublishRig(rig);                 // once (transient-local: late joiners get it)
//   sink.PublishBackground(background);   // once per triple
//   sink.PublishRegions(frame);           // every frame set
//   sink.PublishStatus(status);           // >= 1 Hz (deadline 1 s)
//
// Thread-safe (one mutex; calls from several triple threads are serialised). Never blocks longer
// than kMaxBlockingS: a reliable write that would is dropped and counted (drops()). A region the
// codec refuses (box too large for the resolution, non-finite point) is dropped and counted, with
// its message in stats().last_error. DDS failures other than a timeout throw DdsError.
// The participant must outlive the sink.
#pragma once

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "acquisition/point_region.h"
#include "transport/dds_participant.h"
#include "transport/region_codec.h"

namespace tp::transport {

struct PublisherOptions {
  CodecOptions codec;     // per stream: quantisation step and entropy stage
  std::string node_name;  // if set, an initial "starting" status is published under this source
  void Check() const { codec.Check(); }
};

struct PublisherStats {
  int64_t regions_written = 0;
  int64_t removed_written = 0;
  int64_t backgrounds_written = 0;
  int64_t rigs_written = 0;
  int64_t statuses_written = 0;
  int64_t payload_bytes = 0;  // encoded region bytes written
  int64_t raw_bytes = 0;      // the same regions as float xyz + rgb (15 B / point)
  int64_t drops = 0;          // writes dropped (timeout) plus regions the codec refused
  int64_t encode_errors = 0;
  double encode_s = 0;  // total time in EncodeRegion
  std::string last_error;
};

class DdsRegionSink : public acq::RegionSink {
 public:
  DdsRegionSink(DdsParticipant& participant, PublisherOptions options = {});
  ~DdsRegionSink() override;
  DdsRegionSink(const DdsRegionSink&) = delete;
  DdsRegionSink& operator=(const DdsRegionSink&) = delete;

  void PublishRig(const Rig& rig) override;
  void PublishBackground(const acq::PointRegion& background) override;
  void PublishRegions(const acq::RegionFrame& frame) override;
  void PublishStatus(const acq::NodeStatus& status) override;
  int64_t drops() const override;

  PublisherStats stats() const;
  // Writers (for tests and the benchmark).
  dds_entity_t regions_writer() const { return regions_writer_; }

 private:
  // Encodes into sample_/payload_ and writes on `writer`; false when dropped.
  bool WriteRegion(dds_entity_t writer, const acq::PointRegion& region, bool* encode_failed);
  bool Write(dds_entity_t writer, const void* sample, const char* what);

  DdsParticipant& participant_;
  PublisherOptions options_;
  mutable std::mutex mutex_;
  PublisherStats stats_;
  CodecScratch scratch_;
  std::vector<uint8_t> payload_;
  dds_entity_t regions_writer_ = 0, removed_writer_ = 0, background_writer_ = 0, rig_writer_ = 0,
               status_writer_ = 0;
};

}  // namespace tp::transport
