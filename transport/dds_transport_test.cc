// The DDS transport end to end in one process (plus a publisher child process for liveliness):
// round trip, removal, late joiner, bad samples, deadline and dead-node detection.
//
// Timing: no assertion on speed. Where the issue states a time target (late joiner within 1 s,
// dead node within 2 s), the test checks that it happens within a generous functional timeout
// (5-10 s: shared 2-core machines stall) and records the measured time as a test property;
// tp_bench_transport measures those times.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <map>
#include <thread>

#include "core/check.h"
#include "core/subprocess.h"
#include "core/test_support.h"
#include "tp_transport.h"
#include "transport/dds_region_sink.h"
#include "transport/qos_profiles.h"
#include "transport/region_subscriber.h"
#include "transport/synthetic_regions.h"
#include "transport/synthetic_rig.h"
#include "transport/wire.h"

namespace tp::transport {
namespace {

constexpr double kFunctionalTimeoutS = 10.0;       // "it happens", not "it is fast"
constexpr double kQuantTolerance = 0.5e-3 + 1e-6;  // half a 1 mm step plus float rounding

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// A partition of its own per test, so concurrent test processes on this machine never mix.
DdsOptions UniqueOptions() {
  static int counter = 0;
  DdsOptions o;
  o.partition = "tp_test_" + std::to_string(getpid()) + "_" + std::to_string(++counter);
  return o;
}

// Polls `sub` until `done` or the timeout; calls `tick` between polls (e.g. to republish).
bool PollUntil(RegionSubscriber& sub, const std::function<bool()>& done,
               double timeout_s = kFunctionalTimeoutS, const std::function<void()>& tick = {}) {
  const double end = Now() + timeout_s;
  while (Now() < end) {
    if (done()) return true;
    if (tick) tick();
    sub.Poll(0.05);
  }
  return done();
}

acq::PointRegion Region(const std::string& source, uint32_t id, int64_t frame, int n = 3000) {
  SyntheticRegionOptions o;
  o.num_points = n;
  return MakeSyntheticRegion(source, id, frame, o);
}

void ExpectSameRegion(const acq::PointRegion& got, const acq::PointRegion& want) {
  ASSERT_EQ(got.num_points(), want.num_points());
  EXPECT_EQ(got.source, want.source);
  EXPECT_EQ(got.region_id, want.region_id);
  EXPECT_EQ(got.frame_index, want.frame_index);
  EXPECT_EQ(got.timestamp_s, want.timestamp_s);
  EXPECT_EQ(got.capture_wall_ns, want.capture_wall_ns);
  EXPECT_EQ(got.frame_id, want.frame_id);
  for (int i = 0; i < want.num_points(); ++i) {
    ASSERT_LE((got.points[i] - want.points[i]).cwiseAbs().maxCoeff(), kQuantTolerance)
        << "point " << i;
    ASSERT_EQ(got.colors[i], want.colors[i]) << "point " << i;
  }
}

TEST(DdsTransport, RegionsRigBackgroundStatusAndRemovalRoundTrip) {
  const DdsOptions opts = UniqueOptions();
  DdsParticipant pub_participant(opts), sub_participant(opts);
  DdsRegionSink sink(pub_participant);
  ReceivedScene scene;
  RegionSubscriber sub(sub_participant, {}, scene.Callbacks());

  const Rig rig = MakeSyntheticRig("test_rig", {"t0", "t1"});
  sink.PublishRig(rig);
  const acq::PointRegion background = Region("t0", 0, 0, 20000);
  sink.PublishBackground(background);
  acq::RegionFrame frame;
  frame.source = "t0";
  frame.frame_index = 5;
  for (uint32_t id : {1u, 2u, 3u}) frame.regions.push_back(Region("t0", id, 5));
  acq::NodeStatus status;
  status.source = "t0";
  status.frames_processed = 42;
  status.message = "fine";

  ASSERT_TRUE(PollUntil(
      sub,
      [&] {
        return scene.rig && scene.backgrounds.count("t0") && scene.regions.size() == 3 &&
               scene.status.count("t0");
      },
      kFunctionalTimeoutS,
      [&] {
        sink.PublishRegions(frame);  // best-effort: re-sent like every frame set
        sink.PublishStatus(status);
      }));
  EXPECT_EQ(scene.rig->num_cameras(), 6);
  EXPECT_EQ(scene.rig->triples().size(), 2u);
  EXPECT_EQ(scene.rig->camera(scene.rig->FindCamera("t1_h")).world_from_cam.translation,
            Eigen::Vector3d(0.6, 0, 0));
  ExpectSameRegion(scene.backgrounds.at("t0"), background);
  for (const acq::PointRegion& r : frame.regions)
    ExpectSameRegion(scene.regions.at({"t0", r.region_id}), r);
  EXPECT_EQ(scene.status.at("t0").frames_processed, 42);
  EXPECT_EQ(scene.status.at("t0").message, "fine");
  EXPECT_TRUE(sub.alive().at("t0"));
  EXPECT_EQ(sub.stats().rejected_total(), 0);

  // Region 2 goes away; 1 and 3 are updated.
  acq::RegionFrame next;
  next.source = "t0";
  next.frame_index = 6;
  next.regions = {Region("t0", 1, 6), Region("t0", 3, 6)};
  next.removed = {2};
  sink.PublishRegions(next);
  ASSERT_TRUE(PollUntil(
      sub,
      [&] {
        return scene.regions.size() == 2 && scene.regions.count({"t0", 1}) &&
               scene.regions.at({"t0", 1}).frame_index == 6 &&
               scene.regions.at({"t0", 3}).frame_index == 6;
      },
      kFunctionalTimeoutS,
      [&] {
        sink.PublishRegions({"t0", 6, 0.0, next.regions, {}});
      }));
  EXPECT_EQ(scene.regions.count({"t0", 2}), 0u);
  EXPECT_GE(sub.stats().removed, 1);
  ExpectSameRegion(scene.regions.at({"t0", 3}), next.regions[1]);
  const PublisherStats ps = sink.stats();
  // 3000-point regions at 1 mm: ~3.1 B/point against 15 (region_codec_test checks 5x at 250k
  // points).
  EXPECT_GT(ps.raw_bytes, 4 * ps.payload_bytes);
  EXPECT_EQ(ps.drops, 0);
}

TEST(DdsTransport, OneSinkFedFromSeveralTripleThreads) {
  // The acquisition node calls the sink from one thread per triple.
  const DdsOptions opts = UniqueOptions();
  DdsParticipant pub_participant(opts), sub_participant(opts);
  DdsRegionSink sink(pub_participant);
  ReceivedScene scene;
  SubscriberOptions so;
  so.sources = {"t0", "t1", "t2"};
  RegionSubscriber sub(sub_participant, so, scene.Callbacks());
  ASSERT_TRUE(PollUntil(sub, [&] { return sub.matched_region_writers() > 0; }));
  std::atomic<bool> stop{false};
  std::vector<std::thread> threads;
  for (const std::string source : {"t0", "t1", "t2"}) {
    threads.emplace_back([&, source] {
      for (int64_t frame = 1; !stop; ++frame) {
        acq::RegionFrame f;
        f.source = source;
        f.frame_index = frame;
        f.regions = {Region(source, 1, frame, 2000), Region(source, 2, frame, 2000)};
        sink.PublishRegions(f);
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    });
  }
  const bool all = PollUntil(sub, [&] {
    return scene.regions.size() == 6 && scene.regions_received["t0"] > 20 &&
           scene.regions_received["t1"] > 20 && scene.regions_received["t2"] > 20;
  });
  stop = true;
  for (std::thread& t : threads) t.join();
  ASSERT_TRUE(all);
  for (const auto& [key, r] : scene.regions)
    ExpectSameRegion(r, Region(key.first, key.second, r.frame_index, 2000));
  EXPECT_EQ(sub.stats().rejected_total(), 0);
  EXPECT_EQ(sink.drops(), 0);
}

TEST(DdsTransport, LateJoinerGetsRigAndBackgroundAtOnce) {
  const DdsOptions opts = UniqueOptions();
  DdsParticipant pub_participant(opts);
  DdsRegionSink sink(pub_participant);
  sink.PublishRig(MakeSyntheticRig("late_rig", {"t3"}));
  const acq::PointRegion background = Region("t3", 0, 0, 60000);
  sink.PublishBackground(background);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the station joins later

  const double t0 = Now();
  DdsParticipant sub_participant(opts);
  ReceivedScene scene;
  RegionSubscriber sub(sub_participant, {}, scene.Callbacks());
  ASSERT_TRUE(PollUntil(sub, [&] { return scene.rig && scene.backgrounds.count("t3"); }));
  const double elapsed = Now() - t0;
  RecordProperty("late_join_ms", std::to_string(elapsed * 1e3));
  ExpectSameRegion(scene.backgrounds.at("t3"), background);
  EXPECT_EQ(scene.rig->name(), "late_rig");
}

class BadSamples : public ::testing::Test {
 protected:
  void SetUp() override {
    opts_ = UniqueOptions();
    pub_ = std::make_unique<DdsParticipant>(opts_);
    sub_participant_ = std::make_unique<DdsParticipant>(opts_);
    SubscriberOptions so;
    so.sources = {"t0"};
    sub_ = std::make_unique<RegionSubscriber>(*sub_participant_, so, scene_.Callbacks());
    Qos q;
    ApplyProfile(TopicKind::kRegions, q.get());
    writer_ = DdsCheck(
        dds_create_writer(pub_->publisher(), pub_->regions_topic(), q.get(), nullptr), "writer");
    ApplyProfile(TopicKind::kRig, q.get());
    rig_writer_ = DdsCheck(
        dds_create_writer(pub_->publisher(), pub_->rig_topic(), q.get(), nullptr), "rig writer");
    ASSERT_TRUE(PollUntil(*sub_, [&] {
      return sub_->matched_region_writers() > 0 && sub_->matched_rig_writers() > 0;
    }));
  }
  // Writes `region` encoded at 1 mm with zstd, after `tamper` edits the wire sample.
  void Write(const acq::PointRegion& region,
             const std::function<void(tp_dds_Region*, std::vector<uint8_t>*)>& tamper) {
    EncodedHeader h;
    std::vector<uint8_t> payload;
    CodecScratch scratch;
    EncodeRegion(region, CodecOptions{}, &h, &payload, &scratch);
    tp_dds_Region s{};
    FillRegionSample(region, h, payload, &s);
    if (tamper) {
      tamper(&s, &payload);
      s.payload._buffer = payload.data();
      s.payload._length = s.payload._maximum = static_cast<uint32_t>(payload.size());
    }
    DdsCheck(dds_write(writer_, &s), "dds_write");
  }
  int64_t Rejected(DecodeStatus st) const { return sub_->stats().rejected[static_cast<int>(st)]; }

  DdsOptions opts_;
  std::unique_ptr<DdsParticipant> pub_, sub_participant_;
  ReceivedScene scene_;
  std::unique_ptr<RegionSubscriber> sub_;
  dds_entity_t writer_ = 0, rig_writer_ = 0;
};

TEST_F(BadSamples, EachIsRejectedAndCountedAndTheSceneIsUntouched) {
  const acq::PointRegion good = Region("t0", 1, 10);
  Write(good, nullptr);
  ASSERT_TRUE(PollUntil(*sub_, [&] { return scene_.regions.count({"t0", 1}) > 0; }));

  Write(Region("t0", 2, 11), [](tp_dds_Region* s, std::vector<uint8_t>*) { s->num_points += 5; });
  Write(Region("t0", 3, 11),
        [](tp_dds_Region* s, std::vector<uint8_t>*) { s->resolution_m = 0.f; });
  Write(Region("t0", 4, 11),
        [](tp_dds_Region* s, std::vector<uint8_t>*) { s->resolution_m = 1.f; });
  Write(Region("t0", 5, 11),
        [](tp_dds_Region*, std::vector<uint8_t>* p) { p->resize(p->size() / 2); });
  Write(Region("t0", 6, 11),
        [](tp_dds_Region*, std::vector<uint8_t>* p) { p->resize(p->size() + 64, 0); });
  Write(Region("intruder", 7, 11), nullptr);
  // The same id as the good region, damaged: must not replace it.
  Write(Region("t0", 1, 11),
        [](tp_dds_Region* s, std::vector<uint8_t>* p) { p->resize(p->size() - 1); });
  const acq::PointRegion last = Region("t0", 8, 12);
  Write(last, nullptr);

  ASSERT_TRUE(PollUntil(*sub_, [&] { return scene_.regions.count({"t0", 8}) > 0; }));
  EXPECT_EQ(Rejected(DecodeStatus::kCountMismatch), 1);
  EXPECT_EQ(Rejected(DecodeStatus::kBadQuantisation), 2);
  EXPECT_EQ(Rejected(DecodeStatus::kTruncated), 2);
  EXPECT_EQ(Rejected(DecodeStatus::kOversized), 1);
  EXPECT_EQ(Rejected(DecodeStatus::kUnknownSource), 1);
  EXPECT_EQ(sub_->stats().rejected_total(), 7);
  EXPECT_EQ(sub_->stats().regions, 2);
  ASSERT_EQ(scene_.regions.size(), 2u);
  ExpectSameRegion(scene_.regions.at({"t0", 1}), good);
  ExpectSameRegion(scene_.regions.at({"t0", 8}), last);
}

TEST_F(BadSamples, ARigThatDoesNotParseIsCountedAndTheOldOneKept) {
  const Rig rig = MakeSyntheticRig("good_rig", {"t0"});
  const std::string yaml = RigToYaml(rig);
  tp_dds_RigCalibration s{};
  s.rig_name = CStr(rig.name());
  s.source = CStr(std::string("t0"));
  s.rig_yaml = CStr(yaml);
  DdsCheck(dds_write(rig_writer_, &s), "dds_write(rig)");
  ASSERT_TRUE(PollUntil(*sub_, [&] { return scene_.rig.has_value(); }));
  const std::string broken = "rig_name: broken_rig\ncameras:\n  - name: c0\n    image_width: -3\n";
  const std::string name = "broken_rig";
  s.rig_name = CStr(name);
  s.rig_yaml = CStr(broken);
  DdsCheck(dds_write(rig_writer_, &s), "dds_write(rig)");
  ASSERT_TRUE(PollUntil(*sub_, [&] { return sub_->stats().bad_rigs > 0; }));
  EXPECT_EQ(sub_->stats().bad_rigs, 1);
  EXPECT_EQ(scene_.rig->name(), "good_rig");
}

TEST(DdsTransport, SilentStatusCountsMissedDeadlines) {
  const DdsOptions opts = UniqueOptions();
  DdsParticipant pub_participant(opts), sub_participant(opts);
  PublisherOptions po;
  po.node_name = "t5";  // one "starting" status, then silence
  ReceivedScene scene;
  RegionSubscriber sub(sub_participant, {}, scene.Callbacks());
  DdsRegionSink sink(pub_participant, po);
  ASSERT_TRUE(PollUntil(sub, [&] { return scene.status.count("t5") > 0; }));
  ASSERT_TRUE(PollUntil(sub, [&] { return sub.stats().deadline_missed >= 1; }));
  EXPECT_TRUE(sub.alive().at("t5"));  // silent is not dead: its participant is still there
}

// ---------------------------------------------------------------------------------------------
// The capture stamp and the parts of a region's age (RegionInfo).

constexpr int64_t kMs = 1000000;  // ns
// Epoch seconds in a double (~1.7e9 s) resolve 0.24 us; the parts themselves are integer-ns
// differences, exact to the clock's 1 ns.
constexpr double kEpochDoubleToleranceS = 1e-6;

TEST(DdsRegionTimes, PartsFromTheThreeStampsAndThePolicyForUnknownAndSkewedClocks) {
  const int64_t capture = 1'700'000'000'000'000'000, write = capture + 7 * kMs,
                take = write + 2 * kMs;
  RegionInfo info;
  FillRegionTimes(capture, write, take, &info);
  EXPECT_TRUE(info.capture_known());
  EXPECT_FALSE(info.clock_skew);
  EXPECT_DOUBLE_EQ(info.capture_to_write_s, 7e-3);
  EXPECT_DOUBLE_EQ(info.latency_s, 2e-3);
  EXPECT_DOUBLE_EQ(info.capture_to_take_s(), 9e-3);
  EXPECT_NEAR(info.capture_wall_s, 1.7e9, kEpochDoubleToleranceS);
  EXPECT_NEAR(info.take_wall_s, 1.7e9 + 9e-3, kEpochDoubleToleranceS);

  // Unknown (0): NaN parts, not an age since 1970; not a skew. The DDS latency stays.
  FillRegionTimes(0, write, take, &info);
  EXPECT_FALSE(info.capture_known());
  EXPECT_FALSE(info.clock_skew);
  EXPECT_TRUE(std::isnan(info.capture_wall_s));
  EXPECT_TRUE(std::isnan(info.capture_to_write_s));
  EXPECT_TRUE(std::isnan(info.capture_to_take_s()));
  EXPECT_DOUBLE_EQ(info.latency_s, 2e-3);

  // Within the tolerance after the write (synchronised hosts): believed, slightly negative.
  const int64_t tol = static_cast<int64_t>(kClockSkewToleranceS * 1e9);
  FillRegionTimes(write + tol, write, write + tol, &info);
  EXPECT_TRUE(info.capture_known());
  EXPECT_FALSE(info.clock_skew);
  EXPECT_DOUBLE_EQ(info.capture_to_write_s, -kClockSkewToleranceS);
  // One ns beyond it after the write, or after the take: a clock ahead. Flagged, parts NaN, the
  // stamp kept as received.
  FillRegionTimes(write + tol + 1, write, take, &info);
  EXPECT_TRUE(info.clock_skew);
  EXPECT_FALSE(info.capture_known());
  EXPECT_TRUE(std::isnan(info.capture_to_take_s()));
  EXPECT_NEAR(info.capture_wall_s, (write + tol + 1) * 1e-9, kEpochDoubleToleranceS);
  FillRegionTimes(take + tol + 1, take + 2 * tol, take, &info);  // write after take: skewed pair
  EXPECT_TRUE(info.clock_skew);
  // Negative: no clock gives that.
  FillRegionTimes(-5, write, take, &info);
  EXPECT_TRUE(info.clock_skew);
  EXPECT_FALSE(info.capture_known());
  // Reused RegionInfo: a good stamp after a bad one clears the flag.
  FillRegionTimes(capture, write, take, &info);
  EXPECT_FALSE(info.clock_skew);
  EXPECT_TRUE(info.capture_known());
}

// What the subscriber reported for each region id (the last sample of each).
struct InfoLog {
  std::map<uint32_t, RegionInfo> region, background;
  std::map<uint32_t, int64_t> stamp;  // the decoded region's capture_wall_ns
  std::map<uint32_t, int64_t> count;  // region samples delivered
  SubscriberCallbacks Chain() {
    SubscriberCallbacks c;
    c.on_region = [this](const acq::PointRegion& r, const RegionInfo& info) {
      region[r.region_id] = info;
      stamp[r.region_id] = r.capture_wall_ns;
      ++count[r.region_id];
    };
    c.on_background = [this](const acq::PointRegion& r, const RegionInfo& info) {
      background[r.region_id] = info;
    };
    return c;
  }
};

// The wall-clock stamp of a sample's time part, back in integer ns (the parts are exact to 1 ns,
// epoch seconds in a double are not).
int64_t Ns(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

TEST(DdsTransport, CaptureStampArrivesAndItsPartsAreOrdered) {
  const DdsOptions opts = UniqueOptions();
  DdsParticipant pub_participant(opts), sub_participant(opts);
  DdsRegionSink sink(pub_participant);
  ReceivedScene scene;
  InfoLog log;
  SubscriberOptions so;
  so.sources = {"t0"};
  RegionSubscriber sub(sub_participant, so, scene.Callbacks(log.Chain()));
  // A raw reader of the removal notices, to see their stamp (on_removed does not pass it).
  Qos q;
  ApplyProfile(TopicKind::kRemoved, q.get());
  const dds_entity_t removed_reader =
      DdsCheck(dds_create_reader(sub_participant.subscriber(), sub_participant.removed_topic(),
                                 q.get(), nullptr),
               "removed reader");
  ASSERT_TRUE(PollUntil(sub, [&] {
    dds_subscription_matched_status_t m;
    DdsCheck(dds_get_subscription_matched_status(removed_reader, &m), "matched(removed)");
    return sub.matched_region_writers() > 0 && m.current_count > 0;
  }));

  // "Captured", then 3 ms of "processing" before the first write: capture_to_write_s >= 3 ms.
  constexpr int64_t kProcessingNs = 3 * kMs;
  const int64_t captured = acq::WallClockNs();
  acq::PointRegion background = Region("t0", 0, 0, 5000);
  background.capture_wall_ns = captured;
  acq::RegionFrame frame;
  frame.source = "t0";
  frame.frame_index = 5;
  frame.capture_wall_ns = captured;
  frame.regions = {Region("t0", 1, 5)};
  frame.regions[0].capture_wall_ns = captured;
  while (acq::WallClockNs() < captured + kProcessingNs)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const int64_t first_write = acq::WallClockNs();
  sink.PublishBackground(background);
  ASSERT_TRUE(PollUntil(
      sub, [&] { return log.region.count(1) > 0 && log.background.count(0) > 0; },
      kFunctionalTimeoutS, [&] { sink.PublishRegions(frame); }));  // best-effort: re-sent
  const int64_t after_take = acq::WallClockNs();

  EXPECT_EQ(log.stamp.at(1), captured);  // exact, as written
  for (const RegionInfo& info : {log.region.at(1), log.background.at(0)}) {
    ASSERT_TRUE(info.capture_known());
    EXPECT_FALSE(info.clock_skew);
    EXPECT_NEAR(info.capture_wall_s, captured * 1e-9, kEpochDoubleToleranceS);
    // capture <= write <= take, each inside the window in which the test did it.
    EXPECT_GE(info.capture_to_write_s, kProcessingNs * 1e-9);
    EXPECT_GE(info.latency_s, 0.0);
    const int64_t write = captured + Ns(info.capture_to_write_s);
    const int64_t take = write + Ns(info.latency_s);
    EXPECT_GE(write, first_write);  // the DDS source timestamp is the same CLOCK_REALTIME
    EXPECT_LE(take, after_take);
    EXPECT_NEAR(info.take_wall_s, take * 1e-9, kEpochDoubleToleranceS);
    EXPECT_NEAR(info.capture_to_take_s(), (take - captured) * 1e-9, 1e-9);
  }
  EXPECT_EQ(sub.stats().clock_skew, 0);
  EXPECT_EQ(sub.stats().unknown_capture, 0);

  // The removal notice carries the frame's stamp.
  acq::RegionFrame gone;
  gone.source = "t0";
  gone.frame_index = 6;
  gone.capture_wall_ns = captured + 100 * kMs;
  gone.removed = {1};
  sink.PublishRegions(gone);
  tp_dds_RegionRemoved notice{};
  void* ptr = &notice;
  dds_sample_info_t si;
  bool got = false;
  for (double end = Now() + kFunctionalTimeoutS; !got && Now() < end;) {
    const int n = DdsCheck(dds_take(removed_reader, &ptr, &si, 1, 1), "take removed");
    got = n == 1 && si.valid_data;
    if (!got) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(got);
  EXPECT_EQ(notice.region_id, 1u);
  EXPECT_EQ(notice.capture_wall_ns, gone.capture_wall_ns);
  dds_sample_free(&notice, &tp_dds_RegionRemoved_desc, DDS_FREE_CONTENTS);
  dds_delete(removed_reader);
}

TEST(DdsTransport, UnknownAndFutureCaptureStampsAreReportedNotMistakenForAges) {
  const DdsOptions opts = UniqueOptions();
  DdsParticipant pub_participant(opts), sub_participant(opts);
  DdsRegionSink sink(pub_participant);
  ReceivedScene scene;
  InfoLog log;
  SubscriberOptions so;
  so.sources = {"t0"};
  RegionSubscriber sub(sub_participant, so, scene.Callbacks(log.Chain()));
  ASSERT_TRUE(PollUntil(sub, [&] { return sub.matched_region_writers() > 0; }));
  acq::RegionFrame frame;
  frame.source = "t0";
  frame.frame_index = 9;
  frame.regions = {Region("t0", 1, 9), Region("t0", 2, 9), Region("t0", 3, 9)};
  frame.regions[0].capture_wall_ns = 0;                      // unknown (an old or synthetic writer)
  const int64_t future = acq::WallClockNs() + 10'000 * kMs;  // a node clock 10 s ahead
  frame.regions[1].capture_wall_ns = future;
  frame.regions[2].capture_wall_ns = acq::WallClockNs();  // a good one beside them
  ASSERT_TRUE(PollUntil(
      sub, [&] { return log.region.size() == 3; }, kFunctionalTimeoutS,
      [&] { sink.PublishRegions(frame); }));

  const RegionInfo& unknown = log.region.at(1);
  EXPECT_FALSE(unknown.capture_known());
  EXPECT_FALSE(unknown.clock_skew);
  EXPECT_TRUE(std::isnan(unknown.capture_wall_s));
  EXPECT_TRUE(std::isnan(unknown.capture_to_take_s()));  // not ~1.7e9 s
  EXPECT_GE(unknown.latency_s, 0.0);
  EXPECT_LT(unknown.latency_s, kFunctionalTimeoutS);  // write -> take is still measured

  const RegionInfo& skewed = log.region.at(2);
  EXPECT_TRUE(skewed.clock_skew);
  EXPECT_FALSE(skewed.capture_known());
  EXPECT_TRUE(std::isnan(skewed.capture_to_take_s()));  // not a negative age
  EXPECT_NEAR(skewed.capture_wall_s, future * 1e-9, kEpochDoubleToleranceS);
  // The region itself is delivered: only its stamp is not believed.
  EXPECT_EQ(scene.regions.count({"t0", 2}), 1u);
  EXPECT_EQ(log.stamp.at(2), future);

  EXPECT_TRUE(log.region.at(3).capture_known());
  EXPECT_GE(log.region.at(3).capture_to_take_s(), 0.0);
  // Counted once per delivered sample (the frame is re-sent until all three are in).
  const SubscriberStats& st = sub.stats();
  EXPECT_EQ(st.unknown_capture, log.count.at(1));
  EXPECT_EQ(st.clock_skew, log.count.at(2));
  EXPECT_EQ(st.rejected_total(), 0);
}

// A publisher child process (tp_publish_synthetic), killed or stopped by the test.
tp::Subprocess ChildPublisher(const DdsOptions& opts, const std::string& source) {
  return tp::Subprocess({TP_PUBLISH_SYNTHETIC, "--partition", opts.partition, "--source", source,
                         "--rate", "20", "--points", "2000", "--quiet"});
}

class DeadNode : public ::testing::TestWithParam<int> {};

TEST_P(DeadNode, IsNoticedWhileTheOtherKeepsFlowing) {
  const int sig = GetParam();
  const DdsOptions opts = UniqueOptions();
  DdsParticipant sub_participant(opts);
  ReceivedScene scene;
  double dead_at = -1;
  SubscriberCallbacks chain;
  chain.on_liveliness = [&](const std::string& source, bool alive) {
    if (source == "t1" && !alive && dead_at < 0) dead_at = Now();
  };
  RegionSubscriber sub(sub_participant, {}, scene.Callbacks(chain));
  tp::Subprocess a = ChildPublisher(opts, "t0"), b = ChildPublisher(opts, "t1");
  ASSERT_TRUE(PollUntil(sub, [&] {
    return sub.alive().count("t0") && sub.alive().count("t1") && scene.regions_received["t0"] > 0 &&
           scene.regions_received["t1"] > 0;
  }));
  const double killed_at = Now();
  b.Signal(sig);
  b.Wait();
  ASSERT_TRUE(PollUntil(sub, [&] { return dead_at > 0; }));
  RecordProperty("dead_noticed_ms", std::to_string((dead_at - killed_at) * 1e3));
  EXPECT_FALSE(sub.alive().at("t1"));
  EXPECT_TRUE(sub.alive().at("t0"));
  const int64_t t0_before = scene.regions_received["t0"];
  ASSERT_TRUE(PollUntil(sub, [&] { return scene.regions_received["t0"] > t0_before + 5; }));
  EXPECT_EQ(scene.dead_events.count("t0"), 0u);
  EXPECT_EQ(sub.stats().nodes_lost, 1);
}

INSTANTIATE_TEST_SUITE_P(KilledOrStopped, DeadNode, ::testing::Values(SIGKILL, SIGTERM));

TEST(DdsConfig, EmbeddedLoopbackStaysOnLoopback) {
  const std::string xml = EmbeddedLoopbackConfig();
  EXPECT_NE(xml.find("<NetworkInterface name=\"lo\"/>"), std::string::npos);
  EXPECT_NE(xml.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos);
  EXPECT_NE(xml.find("<Peer address=\"127.0.0.1\"/>"), std::string::npos);
  EXPECT_NE(xml.find("<FragmentSize>62000B</FragmentSize>"), std::string::npos);
}

TEST(DdsConfig, DefaultIsAppliedInCodeWhenCycloneddsUriIsUnset) {
  const char* env = std::getenv("CYCLONEDDS_URI");
  const std::string saved = env ? env : "";
  unsetenv("CYCLONEDDS_URI");
  DdsOptions o = UniqueOptions();
  o.domain_id = 17;
  {
    DdsParticipant p(o);
    EXPECT_EQ(p.config_source(), "embedded loopback");
    DdsParticipant q(o);  // shares the domain created in code
    EXPECT_EQ(q.config_source(), "embedded loopback");
  }
  o.domain_id = 18;
  o.config = EmbeddedLoopbackConfig();
  {
    DdsParticipant p(o);
    EXPECT_EQ(p.config_source(), "options.config");
  }
  if (!saved.empty()) setenv("CYCLONEDDS_URI", saved.c_str(), 1);
}

TEST(DdsConfig, BadOptionsAreNamed) {
  DdsOptions o;
  o.domain_id = 999;
  EXPECT_NE(InputErrorMessage([&] { o.Check(); }).find("'domain' = 999"), std::string::npos);
  o.domain_id = 0;
  o.partition = "a*";
  EXPECT_NE(InputErrorMessage([&] { o.Check(); }).find("wildcards"), std::string::npos);
  SubscriberOptions so;
  so.max_take = 0;
  EXPECT_NE(InputErrorMessage([&] { so.Check(); }).find("max_take"), std::string::npos);
}

}  // namespace
}  // namespace tp::transport
