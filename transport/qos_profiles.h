// Every QoS of the transport, in one place.
//
//   topic            reliability   durability       history          other
//   tp_regions       best-effort   volatile         keep-last 1      liveliness automatic 1 s
//   tp_region_removed reliable     volatile         keep-last 4      liveliness automatic 1 s
//   tp_background    reliable      transient-local  keep-last 1      liveliness automatic 1 s
//   tp_rig           reliable      transient-local  keep-last 1      liveliness automatic 1 s
//   tp_status        reliable      volatile         keep-last 1      deadline 1 s, liveliness
//   automatic 1 s
//
// - Regions are re-sent every frame set, so losing one costs one frame; best-effort keeps a slow
//   reader from throttling the node. Keep-last 1 per (source, region id) instance: a reader that
//   falls behind, or joins late, holds only the latest version of every region (a late joiner gets
//   each live region with the next frame set that carries it).
// - Calibration and background are sent once; reliable + transient-local makes the writer keep the
//   last sample per instance and hand it to every reader that matches later (late-joining station).
// - Liveliness: every writer is automatic with a 1 s lease; when a node dies its writers' lease
//   lapses and each status instance it wrote turns NOT_ALIVE_NO_WRITERS at the reader, which is
//   how RegionSubscriber notices a dead node within the lease (+ discovery slack), i.e. < 2 s.
// - Status: nodes publish at >= 1 Hz (4 Hz recommended); the 1 s requested deadline counts every
//   instance that falls silent (RegionSubscriber::stats().deadline_missed).
// - Reliable writers block at most kMaxBlockingS; a write that would block longer is dropped and
//   counted by the sink.
#pragma once

#include <dds/dds.h>

namespace tp::transport {

inline constexpr double kLivelinessLeaseS = 1.0;
inline constexpr double kStatusDeadlineS = 1.0;
inline constexpr double kStatusPeriodS = 0.25;  // what tp_publish_synthetic uses
inline constexpr double kMaxBlockingS = 0.1;

enum class TopicKind { kRegions, kRemoved, kBackground, kRig, kStatus };

// Owns a dds_qos_t.
class Qos {
 public:
  Qos() : qos_(dds_create_qos()) {}
  ~Qos() { dds_delete_qos(qos_); }
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  dds_qos_t* get() const { return qos_; }

 private:
  dds_qos_t* qos_;
};

// Fills `qos` with the profile of `kind` (writer and reader use the same one).
void ApplyProfile(TopicKind kind, dds_qos_t* qos);

inline dds_duration_t ToDuration(double seconds) {
  return static_cast<dds_duration_t>(seconds * 1e9);
}

}  // namespace tp::transport
