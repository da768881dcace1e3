// Conversions between the contract types (acquisition/point_region.h) and the generated wire types.
// Internal to the transport. The views point into the source objects' strings and buffers (no
// copies); they are valid while those live and are only handed to dds_write, which serialises.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "acquisition/point_region.h"
#include "tp_transport.h"  // generated from idl/tp_transport.idl
#include "transport/region_codec.h"

namespace tp::transport {

inline char* CStr(const std::string& s) { return const_cast<char*>(s.c_str()); }

// Header fields and payload view of a region sample.
inline void FillRegionSample(const acq::PointRegion& region, const EncodedHeader& header,
                             const std::vector<uint8_t>& payload, tp_dds_Region* sample) {
  sample->source = CStr(region.source);
  sample->region_id = region.region_id;
  sample->frame_index = region.frame_index;
  sample->timestamp_s = region.timestamp_s;
  sample->capture_wall_ns = region.capture_wall_ns;
  sample->frame_id = CStr(region.frame_id);
  for (int a = 0; a < 3; ++a) {
    sample->box_min[a] = header.box_min[a];
    sample->box_max[a] = header.box_max[a];
  }
  sample->num_points = header.num_points;
  sample->codec = static_cast<uint8_t>(header.codec);
  sample->resolution_m = header.resolution_m;
  sample->raw_size = header.raw_size;
  sample->payload._buffer = const_cast<uint8_t*>(payload.data());
  sample->payload._length = static_cast<uint32_t>(payload.size());
  sample->payload._maximum = static_cast<uint32_t>(payload.size());
  sample->payload._release = false;
}

inline EncodedHeader HeaderOf(const tp_dds_Region& sample) {
  EncodedHeader h;
  h.codec = static_cast<Codec>(sample.codec);
  h.resolution_m = sample.resolution_m;
  h.num_points = sample.num_points;
  h.raw_size = sample.raw_size;
  for (int a = 0; a < 3; ++a) {
    h.box_min[a] = sample.box_min[a];
    h.box_max[a] = sample.box_max[a];
  }
  return h;
}

inline void FillStatusSample(const acq::NodeStatus& s, tp_dds_NodeStatus* w) {
  w->source = CStr(s.source);
  w->frames_per_s = s.frames_per_s;
  w->frames_processed = s.frames_processed;
  w->frames_skipped = s.frames_skipped;
  w->frames_dropped = s.frames_dropped;
  w->regions_emitted = s.regions_emitted;
  w->sink_drops = s.sink_drops;
  w->mean_latency_ms = s.mean_latency_ms;
  w->healthy = s.healthy;
  w->message = CStr(s.message);
}

inline void StatusFromSample(const tp_dds_NodeStatus& w, acq::NodeStatus* s) {
  s->source = w.source ? w.source : "";
  s->frames_per_s = w.frames_per_s;
  s->frames_processed = w.frames_processed;
  s->frames_skipped = w.frames_skipped;
  s->frames_dropped = w.frames_dropped;
  s->regions_emitted = w.regions_emitted;
  s->sink_drops = w.sink_drops;
  s->mean_latency_ms = w.mean_latency_ms;
  s->healthy = w.healthy;
  s->message = w.message ? w.message : "";
}

}  // namespace tp::transport
