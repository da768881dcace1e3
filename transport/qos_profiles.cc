#include "transport/qos_profiles.h"

namespace tp::transport {

void ApplyProfile(TopicKind kind, dds_qos_t* qos) {
  dds_qset_liveliness(qos, DDS_LIVELINESS_AUTOMATIC, ToDuration(kLivelinessLeaseS));
  switch (kind) {
    case TopicKind::kRegions:
      dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
      dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
      break;
    case TopicKind::kRemoved:
      dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, ToDuration(kMaxBlockingS));
      dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 4);
      break;
    case TopicKind::kBackground:
    case TopicKind::kRig:
      dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, ToDuration(kMaxBlockingS));
      dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
      break;
    case TopicKind::kStatus:
      dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, ToDuration(kMaxBlockingS));
      dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
      dds_qset_deadline(qos, ToDuration(kStatusDeadlineS));
      break;
  }
}

}  // namespace tp::transport
