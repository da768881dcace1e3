// RegionSubscriber: what the local station (and tp_listen) uses to receive the remote scene.
//
//   DdsParticipant participant(dds_options);
//   ReceivedScene scene;                               // or your own callbacks
//   RegionSubscriber sub(participant, {}, scene.Callbacks());
//   while (running) sub.Poll(0.1);                     // waits <= 0.1 s, takes and dispatches all
//
// Poll() waits on one waitset (data on any of the five readers, liveliness or deadline changes),
// takes everything into preallocated sample arrays (SubscriberOptions::max_take per reader),
// decodes regions into a reused PointRegion and calls the callbacks on the calling thread. The
// PointRegion handed to on_region / on_background is only valid during the call: copy what you
// keep.
//
// Bad samples are rejected and counted (stats().rejected[DecodeStatus]) and nothing else changes:
// declared count not matching the payload, out-of-range quantisation, truncated or oversized
// payload, unknown codec, points outside the box, and regions from an unknown source. Known
// sources: SubscriberOptions::sources, plus the triple names of every rig received; with
// accept_any_source every source is accepted. A rig sample whose YAML does not parse is counted in
// bad_rigs.
//
// A node is "alive" from its first status sample; it is declared dead (on_liveliness(source,
// false), stats().nodes_lost) when its status instance turns NOT_ALIVE_NO_WRITERS (the writer was
// deleted: orderly exit) or when the status writer disappears because its participant's 1 s lease
// lapsed (process killed, host gone: noticed about 1 s after the last message).
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "acquisition/point_region.h"
#include "calib/rig.h"
#include "transport/dds_participant.h"
#include "transport/region_codec.h"

struct tp_dds_Region;  // generated wire type

namespace tp::transport {

struct SubscriberOptions {
  std::vector<std::string> sources;  // accepted region sources (plus the received rigs' triples)
  bool accept_any_source = false;
  int max_take = 8;  // preallocated samples per reader and take call
  void Check() const;
};

// A capture stamp this much later than the DDS write time (or the take time) is not believed: the
// node's clock is ahead (RegionInfo::clock_skew). On one host both are the same CLOCK_REALTIME and
// the stamp is taken before the write, so any positive amount is wrong; the margin leaves room for
// hosts synchronised by NTP or PTP (typically well under 1 ms on a LAN).
constexpr double kClockSkewToleranceS = 1e-3;

// Per received region sample: the age of the region from its capture, in parts.
//
//   capture_wall_s --(capture_to_write_s: node processing + queueing)--> DDS write (source
//   timestamp) --(latency_s: DDS, write to take)--> take_wall_s
//
// Clocks: every time here is CLOCK_REALTIME (acq::WallClockNs, and Cyclone's dds_time() for the
// source timestamp). capture_wall_s and the write time come from the node's host, take_wall_s
// from this one: on one host they compare directly; across hosts only as well as the hosts'
// clocks are synchronised (NTP, PTP), and an unsynchronised pair gives meaningless parts.
//
// Unknown capture: a region whose stamp is 0 (an old or a synthetic writer that sets none) has
// capture_wall_s, capture_to_write_s and capture_to_take_s() NaN (never an age measured from 1970).
// Bad clock: a stamp after the write or take time by more than kClockSkewToleranceS, or a
// negative one, sets clock_skew (and counts SubscriberStats::clock_skew); the region is delivered
// as usual, capture_wall_s keeps the stamp as received, and both capture-based parts are NaN.
// Within the tolerance the parts are reported as measured (they may then be slightly negative
// across hosts; on one host they are >= 0).
struct RegionInfo {
  size_t payload_bytes = 0;
  double latency_s = 0;  // take time minus the writer's source timestamp (write -> take)
  double decode_s = 0;
  double take_wall_s = 0;  // when this process took the sample (CLOCK_REALTIME, s since epoch)
  double capture_wall_s = std::numeric_limits<double>::quiet_NaN();  // the stamp (s since epoch)
  double capture_to_write_s = std::numeric_limits<double>::quiet_NaN();  // capture -> write
  bool clock_skew = false;  // the capture stamp is in the future or negative (see above)

  // Whether the capture-based parts are valid (a stamp is known and believable).
  bool capture_known() const { return std::isfinite(capture_to_write_s); }
  // The region's age at take from its capture (capture_to_write_s + latency_s); NaN if unknown.
  double capture_to_take_s() const { return capture_to_write_s + latency_s; }
};

// Sets the time fields of `info` (take_wall_s, latency_s, capture_wall_s, capture_to_write_s,
// clock_skew) from the region's capture stamp, the DDS source timestamp and the take time, all
// CLOCK_REALTIME ns, with the policy above. What Poll() does for every region; public for tests.
void FillRegionTimes(int64_t capture_wall_ns, int64_t write_wall_ns, int64_t take_wall_ns,
                     RegionInfo* info);

struct SubscriberCallbacks {
  std::function<void(const acq::PointRegion&, const RegionInfo&)> on_region;
  std::function<void(const std::string& source, uint32_t region_id, int64_t frame_index)>
      on_removed;
  std::function<void(const acq::PointRegion&, const RegionInfo&)> on_background;
  std::function<void(const Rig&, const std::string& source)> on_rig;
  std::function<void(const acq::NodeStatus&)> on_status;
  std::function<void(const std::string& source, bool alive)> on_liveliness;
};

struct SubscriberStats {
  int64_t regions = 0, removed = 0, backgrounds = 0, rigs = 0, statuses = 0;
  int64_t rejected[kNumDecodeStatus] = {};  // by reason (index DecodeStatus; kOk unused)
  int64_t bad_rigs = 0;
  int64_t samples_lost = 0;     // DDS sample-lost count on the regions reader
  int64_t deadline_missed = 0;  // status instances silent for longer than the 1 s deadline
  int64_t nodes_lost = 0;       // alive -> dead transitions
  int64_t unknown_capture = 0;  // regions and backgrounds delivered without a capture stamp (0)
  int64_t clock_skew = 0;       // ... with a stamp in the future or negative (RegionInfo)
  int64_t rejected_total() const {
    int64_t n = 0;
    for (int64_t r : rejected) n += r;
    return n;
  }
};

class RegionSubscriber {
 public:
  // Creates the readers (qos_profiles.h) and the waitset. The participant must outlive this.
  RegionSubscriber(DdsParticipant& participant, SubscriberOptions options,
                   SubscriberCallbacks callbacks);
  ~RegionSubscriber();
  RegionSubscriber(const RegionSubscriber&) = delete;
  RegionSubscriber& operator=(const RegionSubscriber&) = delete;

  // Waits up to timeout_s for anything to arrive, then takes and dispatches all that is there.
  // Returns the number of samples handled (valid or rejected).
  int Poll(double timeout_s);

  const SubscriberStats& stats() const { return stats_; }
  bool IsKnownSource(const std::string& source) const;
  // Sources with a live status writer right now.
  const std::map<std::string, bool>& alive() const { return alive_; }
  // Number of publications matched on the regions and rig readers (for waiting on discovery).
  int matched_region_writers() const;
  int matched_rig_writers() const;

 private:
  struct Impl;
  int TakeRegions(dds_entity_t reader, bool background);
  int ReadBackgrounds();
  void HandleRegionSample(const ::tp_dds_Region& sample, const dds_sample_info_t& info,
                          bool background);
  int TakeRemoved();
  int TakeRigs();
  int TakeStatus();
  void UpdateStatuses();
  void CheckStatusWriters();
  void MarkDead(const std::string& source);

  DdsParticipant& participant_;
  SubscriberOptions options_;
  SubscriberCallbacks callbacks_;
  SubscriberStats stats_;
  std::set<std::string> known_sources_;
  std::set<std::string> newly_known_;  // named by a rig since the last ReadBackgrounds
  std::map<std::string, bool> alive_;
  std::map<dds_instance_handle_t, std::string> writer_source_;  // status writer -> its source
  std::unique_ptr<Impl> impl_;
  acq::PointRegion decoded_;
  CodecScratch scratch_;
  dds_entity_t regions_reader_ = 0, removed_reader_ = 0, background_reader_ = 0, rig_reader_ = 0,
               status_reader_ = 0;
  dds_entity_t waitset_ = 0;
};

// The latest remote scene, filled by RegionSubscriber callbacks (tp_listen, tests). Not
// thread-safe: use it from the thread that calls Poll().
struct ReceivedScene {
  std::map<std::pair<std::string, uint32_t>, acq::PointRegion> regions;  // (source, region id)
  std::map<std::string, acq::PointRegion> backgrounds;                   // by source
  std::optional<Rig> rig;
  std::map<std::string, acq::NodeStatus> status;
  std::map<std::string, int64_t> regions_received;  // samples accepted per source
  std::map<std::string, std::set<uint32_t>> region_ids_seen;
  std::map<std::string, int> dead_events;  // per source

  // Callbacks that keep this scene up to date; `chain` (optional) is called after each.
  SubscriberCallbacks Callbacks(const SubscriberCallbacks& chain = {});
  // All points (backgrounds and regions) in one cloud.
  void Collect(std::vector<Eigen::Vector3f>* points, std::vector<acq::Rgb8>* colors) const;
};

}  // namespace tp::transport
