#include "transport/region_subscriber.h"

#include <algorithm>
#include <chrono>
#include <limits>

#include "core/check.h"
#include "transport/qos_profiles.h"
#include "transport/wire.h"

namespace tp::transport {
namespace {

// Preallocated samples for one reader's take calls; freed with their contents at the end.
template <typename T>
struct SampleArray {
  SampleArray(const dds_topic_descriptor_t* d, int n) : desc(d), samples(n), ptrs(n), infos(n) {
    for (int i = 0; i < n; ++i) ptrs[i] = &samples[i];
  }
  ~SampleArray() {
    for (T& s : samples) dds_sample_free(&s, desc, DDS_FREE_CONTENTS);
  }
  int Take(dds_entity_t reader, const char* what) {
    const int n = static_cast<int>(samples.size());
    return DdsCheck(dds_take(reader, ptrs.data(), infos.data(), n, n),
                    std::string("dds_take(") + what + ")");
  }
  // Reads (leaves the samples in the reader's cache); `mask` selects sample/view/instance states.
  int Read(dds_entity_t reader, uint32_t mask, const char* what) {
    const int n = static_cast<int>(samples.size());
    return DdsCheck(dds_read_mask(reader, ptrs.data(), infos.data(), n, n, mask),
                    std::string("dds_read(") + what + ")");
  }
  const dds_topic_descriptor_t* desc;
  std::vector<T> samples;
  std::vector<void*> ptrs;
  std::vector<dds_sample_info_t> infos;
};

double Seconds(std::chrono::steady_clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

}  // namespace

// Differences are taken in integer ns, so the parts are exact to the clocks' resolution.
void FillRegionTimes(int64_t capture_wall_ns, int64_t write_wall_ns, int64_t take_wall_ns,
                     RegionInfo* info) {
  info->take_wall_s = static_cast<double>(take_wall_ns) * 1e-9;
  // The source timestamp is the remote writer's: any int64. A difference beyond int64 (issue 17's
  // fuzzer) is taken in double, as absurd as the stamp but defined.
  int64_t latency_ns = 0;
  info->latency_s =
      __builtin_sub_overflow(take_wall_ns, write_wall_ns, &latency_ns)
          ? (static_cast<double>(take_wall_ns) - static_cast<double>(write_wall_ns)) * 1e-9
          : static_cast<double>(latency_ns) * 1e-9;
  info->capture_wall_s = std::numeric_limits<double>::quiet_NaN();
  info->capture_to_write_s = std::numeric_limits<double>::quiet_NaN();
  info->clock_skew = false;
  if (capture_wall_ns == 0) return;  // unknown: the capture parts stay NaN
  info->capture_wall_s = static_cast<double>(capture_wall_ns) * 1e-9;
  const int64_t tolerance_ns = static_cast<int64_t>(kClockSkewToleranceS * 1e9);
  // capture - tolerance cannot overflow once capture >= 0; write + tolerance could.
  if (capture_wall_ns < 0 || capture_wall_ns - tolerance_ns > write_wall_ns ||
      capture_wall_ns - tolerance_ns > take_wall_ns) {
    info->clock_skew = true;
    return;
  }
  info->capture_to_write_s = static_cast<double>(write_wall_ns - capture_wall_ns) * 1e-9;
}

struct RegionSubscriber::Impl {
  explicit Impl(int n)
      : regions(&tp_dds_Region_desc, n),
        backgrounds(&tp_dds_Region_desc, 1),
        removed(&tp_dds_RegionRemoved_desc, n),
        rigs(&tp_dds_RigCalibration_desc, 2),
        status(&tp_dds_NodeStatus_desc, n) {}
  SampleArray<tp_dds_Region> regions, backgrounds;
  SampleArray<tp_dds_RegionRemoved> removed;
  SampleArray<tp_dds_RigCalibration> rigs;
  SampleArray<tp_dds_NodeStatus> status;
};

void SubscriberOptions::Check() const {
  TP_THROW_UNLESS(max_take >= 1 && max_take <= 1024,
                  "subscriber option 'max_take' = " << max_take << ": must lie in [1, 1024]");
  for (const std::string& s : sources)
    TP_THROW_UNLESS(!s.empty(), "subscriber option 'sources': empty source name");
}

RegionSubscriber::RegionSubscriber(DdsParticipant& participant, SubscriberOptions options,
                                   SubscriberCallbacks callbacks)
    : participant_(participant), options_(std::move(options)), callbacks_(std::move(callbacks)) {
  options_.Check();
  known_sources_.insert(options_.sources.begin(), options_.sources.end());
  impl_ = std::make_unique<Impl>(options_.max_take);
  auto reader = [&](dds_entity_t topic, TopicKind kind, const char* name) {
    Qos q;
    ApplyProfile(kind, q.get());
    return DdsCheck(dds_create_reader(participant_.subscriber(), topic, q.get(), nullptr),
                    std::string("dds_create_reader(") + name + ")");
  };
  regions_reader_ = reader(participant_.regions_topic(), TopicKind::kRegions, kRegionsTopic);
  removed_reader_ = reader(participant_.removed_topic(), TopicKind::kRemoved, kRemovedTopic);
  background_reader_ =
      reader(participant_.background_topic(), TopicKind::kBackground, kBackgroundTopic);
  rig_reader_ = reader(participant_.rig_topic(), TopicKind::kRig, kRigTopic);
  status_reader_ = reader(participant_.status_topic(), TopicKind::kStatus, kStatusTopic);
  waitset_ = DdsCheck(dds_create_waitset(participant_.participant()), "dds_create_waitset");
  for (dds_entity_t r :
       {regions_reader_, removed_reader_, background_reader_, rig_reader_, status_reader_}) {
    // Unread samples only: backgrounds are read, not taken, and stay in the cache.
    const dds_entity_t rc =
        DdsCheck(dds_create_readcondition(
                     r, DDS_NOT_READ_SAMPLE_STATE | DDS_ANY_VIEW_STATE | DDS_ANY_INSTANCE_STATE),
                 "dds_create_readcondition");
    DdsCheck(dds_waitset_attach(waitset_, rc, r), "dds_waitset_attach(read condition)");
  }
  DdsCheck(dds_set_status_mask(status_reader_, DDS_LIVELINESS_CHANGED_STATUS |
                                                   DDS_REQUESTED_DEADLINE_MISSED_STATUS),
           "dds_set_status_mask(tp_status reader)");
  DdsCheck(dds_set_status_mask(regions_reader_, DDS_SAMPLE_LOST_STATUS),
           "dds_set_status_mask(tp_regions reader)");
  DdsCheck(dds_waitset_attach(waitset_, status_reader_, status_reader_),
           "dds_waitset_attach(tp_status reader)");
  DdsCheck(dds_waitset_attach(waitset_, regions_reader_, regions_reader_),
           "dds_waitset_attach(tp_regions reader)");
}

RegionSubscriber::~RegionSubscriber() {
  if (waitset_ > 0) dds_delete(waitset_);
  for (dds_entity_t r :
       {regions_reader_, removed_reader_, background_reader_, rig_reader_, status_reader_}) {
    if (r > 0) dds_delete(r);  // deletes its read condition too
  }
}

bool RegionSubscriber::IsKnownSource(const std::string& source) const {
  return options_.accept_any_source || known_sources_.count(source) > 0;
}

int RegionSubscriber::matched_region_writers() const {
  dds_subscription_matched_status_t st;
  DdsCheck(dds_get_subscription_matched_status(regions_reader_, &st),
           "dds_get_subscription_matched_status(tp_regions)");
  return static_cast<int>(st.current_count);
}

int RegionSubscriber::matched_rig_writers() const {
  dds_subscription_matched_status_t st;
  DdsCheck(dds_get_subscription_matched_status(rig_reader_, &st),
           "dds_get_subscription_matched_status(tp_rig)");
  return static_cast<int>(st.current_count);
}

int RegionSubscriber::Poll(double timeout_s) {
  DdsCheck(dds_waitset_wait(waitset_, nullptr, 0, ToDuration(std::max(0.0, timeout_s))),
           "dds_waitset_wait");
  int handled = 0;
  // Calibration first, so a rig arriving with the first regions already names their sources.
  handled += TakeRigs();
  handled += TakeStatus();
  handled += ReadBackgrounds();
  handled += TakeRegions(regions_reader_, false);
  handled += TakeRemoved();
  UpdateStatuses();
  return handled;
}

// Backgrounds stay in the reader's cache (keep-last 1 per source), so one that arrived before the
// rig naming its source (counted as unknown then) is delivered once the rig is in.
int RegionSubscriber::ReadBackgrounds() {
  SampleArray<tp_dds_Region>& a = impl_->backgrounds;
  int handled = 0;
  const bool rescan = !newly_known_.empty();
  const uint32_t mask =
      rescan ? DDS_ANY_STATE
             : (DDS_NOT_READ_SAMPLE_STATE | DDS_ANY_VIEW_STATE | DDS_ANY_INSTANCE_STATE);
  // One sample per call: dds_read returns the same samples again, so walk the instances with
  // dds_read_next-like masks by reading with a large enough array instead.
  const int want = static_cast<int>(known_sources_.size()) + 16;
  if (static_cast<int>(a.samples.size()) < want) {
    for (tp_dds_Region& s : a.samples) dds_sample_free(&s, a.desc, DDS_FREE_CONTENTS);
    a.samples.assign(want, tp_dds_Region{});
    a.ptrs.resize(want);
    a.infos.resize(want);
    for (int i = 0; i < want; ++i) a.ptrs[i] = &a.samples[i];
  }
  const int n = a.Read(background_reader_, mask, kBackgroundTopic);
  for (int i = 0; i < n; ++i) {
    if (!a.infos[i].valid_data) continue;
    const std::string source = a.samples[i].source ? a.samples[i].source : "";
    const bool was_read = a.infos[i].sample_state == DDS_SST_READ;
    if (was_read && newly_known_.count(source) == 0) continue;  // handled before
    ++handled;
    HandleRegionSample(a.samples[i], a.infos[i], true);
  }
  newly_known_.clear();
  return handled;
}

int RegionSubscriber::TakeRegions(dds_entity_t reader, bool background) {
  SampleArray<tp_dds_Region>& a = impl_->regions;
  int handled = 0;
  for (;;) {
    const int n = a.Take(reader, kRegionsTopic);
    for (int i = 0; i < n; ++i) {
      if (!a.infos[i].valid_data)
        continue;  // unregistered / disposed instance: liveliness comes from tp_status
      ++handled;
      HandleRegionSample(a.samples[i], a.infos[i], background);
    }
    if (n < static_cast<int>(a.samples.size())) break;
  }
  return handled;
}

void RegionSubscriber::HandleRegionSample(const tp_dds_Region& s,
                                          const dds_sample_info_t& sample_info, bool background) {
  {
    {
      const std::string source = s.source ? s.source : "";
      if (!IsKnownSource(source)) {
        ++stats_.rejected[static_cast<int>(DecodeStatus::kUnknownSource)];
        return;
      }
      const auto t0 = std::chrono::steady_clock::now();
      const DecodeStatus st =
          DecodeRegion(HeaderOf(s), s.payload._buffer, s.payload._length, &decoded_, &scratch_);
      if (st != DecodeStatus::kOk) {
        ++stats_.rejected[static_cast<int>(st)];
        return;
      }
      RegionInfo info;
      info.decode_s = Seconds(std::chrono::steady_clock::now() - t0);
      info.payload_bytes = s.payload._length;
      FillRegionTimes(s.capture_wall_ns, sample_info.source_timestamp, acq::WallClockNs(), &info);
      if (info.clock_skew) {
        ++stats_.clock_skew;
      } else if (!info.capture_known()) {
        ++stats_.unknown_capture;
      }
      decoded_.source = source;
      decoded_.region_id = s.region_id;
      decoded_.frame_index = s.frame_index;
      decoded_.timestamp_s = s.timestamp_s;
      decoded_.capture_wall_ns = s.capture_wall_ns;
      decoded_.frame_id = s.frame_id ? s.frame_id : "";
      if (background) {
        ++stats_.backgrounds;
        if (callbacks_.on_background) callbacks_.on_background(decoded_, info);
      } else {
        ++stats_.regions;
        if (callbacks_.on_region) callbacks_.on_region(decoded_, info);
      }
    }
  }
}

int RegionSubscriber::TakeRemoved() {
  SampleArray<tp_dds_RegionRemoved>& a = impl_->removed;
  int handled = 0;
  for (;;) {
    const int n = a.Take(removed_reader_, kRemovedTopic);
    for (int i = 0; i < n; ++i) {
      if (!a.infos[i].valid_data) continue;
      ++handled;
      const tp_dds_RegionRemoved& s = a.samples[i];
      const std::string source = s.source ? s.source : "";
      if (!IsKnownSource(source)) {
        ++stats_.rejected[static_cast<int>(DecodeStatus::kUnknownSource)];
        continue;
      }
      ++stats_.removed;
      if (callbacks_.on_removed) callbacks_.on_removed(source, s.region_id, s.frame_index);
    }
    if (n < static_cast<int>(a.samples.size())) break;
  }
  return handled;
}

int RegionSubscriber::TakeRigs() {
  SampleArray<tp_dds_RigCalibration>& a = impl_->rigs;
  int handled = 0;
  for (;;) {
    const int n = a.Take(rig_reader_, kRigTopic);
    for (int i = 0; i < n; ++i) {
      if (!a.infos[i].valid_data) continue;
      ++handled;
      const tp_dds_RigCalibration& s = a.samples[i];
      const std::string source = s.source ? s.source : "";
      const std::string name = s.rig_name ? s.rig_name : "";
      try {
        Rig rig = ParseRig(s.rig_yaml ? s.rig_yaml : "",
                           "rig sample '" + name + "' from '" + source + "'");
        for (const Triple& t : rig.triples()) {
          if (known_sources_.insert(t.name).second) newly_known_.insert(t.name);
        }
        ++stats_.rigs;
        if (callbacks_.on_rig) callbacks_.on_rig(rig, source);
      } catch (const InputError&) {
        ++stats_.bad_rigs;
      }
    }
    if (n < static_cast<int>(a.samples.size())) break;
  }
  return handled;
}

int RegionSubscriber::TakeStatus() {
  SampleArray<tp_dds_NodeStatus>& a = impl_->status;
  int handled = 0;
  acq::NodeStatus status;
  for (;;) {
    const int n = a.Take(status_reader_, kStatusTopic);
    for (int i = 0; i < n; ++i) {
      ++handled;
      const tp_dds_NodeStatus& s = a.samples[i];
      // Invalid samples carry the key (the source) only.
      const std::string source = s.source ? s.source : "";
      if (!a.infos[i].valid_data) {
        if (a.infos[i].instance_state != DDS_ALIVE_INSTANCE_STATE) MarkDead(source);
        continue;
      }
      ++stats_.statuses;
      writer_source_[a.infos[i].publication_handle] = source;
      bool& alive = alive_[source];
      if (!alive) {
        alive = true;
        if (callbacks_.on_liveliness) callbacks_.on_liveliness(source, true);
      }
      StatusFromSample(s, &status);
      if (callbacks_.on_status) callbacks_.on_status(status);
    }
    if (n < static_cast<int>(a.samples.size())) break;
  }
  return handled;
}

void RegionSubscriber::UpdateStatuses() {
  dds_sample_lost_status_t lost;
  DdsCheck(dds_get_sample_lost_status(regions_reader_, &lost),
           "dds_get_sample_lost_status(tp_regions)");
  stats_.samples_lost = lost.total_count;
  dds_requested_deadline_missed_status_t dl;
  DdsCheck(dds_get_requested_deadline_missed_status(status_reader_, &dl),
           "dds_get_requested_deadline_missed_status");
  stats_.deadline_missed = dl.total_count;
  dds_liveliness_changed_status_t lv;
  DdsCheck(dds_get_liveliness_changed_status(status_reader_, &lv),
           "dds_get_liveliness_changed_status");
  if (lv.alive_count_change != 0 || lv.not_alive_count_change != 0) CheckStatusWriters();
}

void RegionSubscriber::MarkDead(const std::string& source) {
  auto it = alive_.find(source);
  if (it == alive_.end() || !it->second) return;
  it->second = false;
  ++stats_.nodes_lost;
  if (callbacks_.on_liveliness) callbacks_.on_liveliness(source, false);
}

// A writer removed because its participant's lease lapsed (a killed process) leaves its status
// instance ALIVE in Cyclone 0.10 (no NOT_ALIVE_NO_WRITERS sample): so on every liveliness change,
// compare the writers that published each source's status with the ones still matched.
void RegionSubscriber::CheckStatusWriters() {
  std::vector<dds_instance_handle_t> matched(64);
  for (;;) {
    const dds_return_t n =
        DdsCheck(dds_get_matched_publications(status_reader_, matched.data(), matched.size()),
                 "dds_get_matched_publications(tp_status)");
    if (static_cast<size_t>(n) <= matched.size()) {
      matched.resize(static_cast<size_t>(n));
      break;
    }
    matched.resize(static_cast<size_t>(n));
  }
  std::set<std::string> with_writer;
  for (auto it = writer_source_.begin(); it != writer_source_.end();) {
    if (std::find(matched.begin(), matched.end(), it->first) == matched.end()) {
      it = writer_source_.erase(it);
    } else {
      with_writer.insert(it->second);
      ++it;
    }
  }
  for (const auto& [source, alive] : alive_) {
    if (alive && with_writer.count(source) == 0) MarkDead(source);
  }
}

SubscriberCallbacks ReceivedScene::Callbacks(const SubscriberCallbacks& chain) {
  SubscriberCallbacks c;
  c.on_region = [this, chain](const acq::PointRegion& r, const RegionInfo& info) {
    regions[{r.source, r.region_id}] = r;
    ++regions_received[r.source];
    region_ids_seen[r.source].insert(r.region_id);
    if (chain.on_region) chain.on_region(r, info);
  };
  c.on_removed = [this, chain](const std::string& source, uint32_t id, int64_t frame) {
    regions.erase({source, id});
    if (chain.on_removed) chain.on_removed(source, id, frame);
  };
  c.on_background = [this, chain](const acq::PointRegion& r, const RegionInfo& info) {
    backgrounds[r.source] = r;
    if (chain.on_background) chain.on_background(r, info);
  };
  c.on_rig = [this, chain](const Rig& r, const std::string& source) {
    rig = r;
    if (chain.on_rig) chain.on_rig(r, source);
  };
  c.on_status = [this, chain](const acq::NodeStatus& s) {
    status[s.source] = s;
    if (chain.on_status) chain.on_status(s);
  };
  c.on_liveliness = [this, chain](const std::string& source, bool alive) {
    if (!alive) ++dead_events[source];
    if (chain.on_liveliness) chain.on_liveliness(source, alive);
  };
  return c;
}

void ReceivedScene::Collect(std::vector<Eigen::Vector3f>* points,
                            std::vector<acq::Rgb8>* colors) const {
  points->clear();
  colors->clear();
  for (const auto& [source, bg] : backgrounds) {
    points->insert(points->end(), bg.points.begin(), bg.points.end());
    colors->insert(colors->end(), bg.colors.begin(), bg.colors.end());
  }
  for (const auto& [key, r] : regions) {
    points->insert(points->end(), r.points.begin(), r.points.end());
    colors->insert(colors->end(), r.colors.begin(), r.colors.end());
  }
}

}  // namespace tp::transport
