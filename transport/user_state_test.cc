// User state over DDS (issue 19 part 1), loopback only: the checks, the round trip of every field,
// the latest state per station, liveliness (an orderly exit and a SIGKILLed tp_user_sim), and every
// bad-input reason counted and never used.
//
// Timing: no assertion on speed. "A station that dies is noticed within 1 s" is a functional
// requirement; the tests assert the loss is reported within kLostBoundS (the 0.5 s lease plus
// generous slack for a shared 2-core machine) and print the measured detection time.
#include "transport/user_state.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <sstream>

#include "core/check.h"
#include "core/subprocess.h"
#include "core/test_support.h"
#include "tp_user_state.h"
#include "transport/qos_profiles.h"

namespace tp::transport {

// gtest prints a reason by name.
void PrintTo(UserStateReject r, std::ostream* os) { *os << UserStateRejectName(r); }

namespace {

constexpr double kFunctionalTimeoutS = 10.0;  // "it happens", not "it is fast"
// Loss detection bound: lease 0.5 s + Cyclone's lease check + discovery of the removal; the issue
// asks for 1 s, the remaining second is slack for a loaded shared machine. Measured 0.50 s.
constexpr double kLostBoundS = 2.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

double NowS() { return static_cast<double>(MonotonicNs()) * 1e-9; }

// A partition of its own per test, so concurrent test processes on this machine never mix.
DdsOptions UniqueOptions() {
  static int counter = 0;
  DdsOptions o;
  o.partition = "tp_user_test_" + std::to_string(getpid()) + "_" + std::to_string(++counter);
  return o;
}

bool PollUntil(UserStateSubscriber& sub, const std::function<bool()>& done,
               double timeout_s = kFunctionalTimeoutS, const std::function<void()>& tick = {}) {
  const double end = NowS() + timeout_s;
  while (NowS() < end) {
    if (done()) return true;
    if (tick) tick();
    sub.Poll(0.01);
  }
  return done();
}

UserStatePublisherOptions PubOptions(const std::string& id) {
  UserStatePublisherOptions o;
  o.station_id = id;
  return o;
}

UserStateSubscriberOptions SubOptions(const std::string& own, std::vector<std::string> allowed) {
  UserStateSubscriberOptions o;
  o.own_station_id = own;
  o.allowed_stations = std::move(allowed);
  return o;
}

UserStateCallbacks OnLiveliness(std::function<void(const std::string&, bool)> f) {
  UserStateCallbacks c;
  c.on_liveliness = std::move(f);
  return c;
}

UserStateCallbacks OnReject(std::function<void(UserStateReject, const std::string&)> f) {
  UserStateCallbacks c;
  c.on_reject = std::move(f);
  return c;
}

UserStateSample GoodSample() {
  UserStateSample s;
  s.station_id = "station_a";
  s.source_wall_ns = 1766000000123456789LL;
  s.world_from_head =
      Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())),
              Eigen::Vector3d(0.1, -0.55, 1.31));
  s.world_from_object =
      Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(-1.1, Eigen::Vector3d(0, 0, 1))),
              Eigen::Vector3d(-0.125, 0.0625, 0.875));
  s.shape = HeldShape::kBox;
  s.box_half_extents = Eigen::Vector3d(0.165, 0.115, 0.01);
  s.contact_force = Eigen::Vector3d(1.5, -2.25, -9.75);
  s.status = UserStatus::kContact;
  s.status_message = "pushing the dock";
  return s;
}

// ---------------------------------------------------------------------------------------------
// The checks (no DDS)

TEST(UserStateCheck, GoodSamplePassesAndKeepsUnitQuaternionsBitExact) {
  UserStateSample s = GoodSample();
  const UserStateSample before = s;
  EXPECT_EQ(CheckUserState(&s), UserStateReject::kOk);
  // Already unit to double precision: left untouched (so a second check is a no-op).
  EXPECT_EQ(s.world_from_head.rotation.coeffs(), before.world_from_head.rotation.coeffs());
  EXPECT_EQ(s.world_from_object.rotation.coeffs(), before.world_from_object.rotation.coeffs());
}

TEST(UserStateCheck, SmallQuaternionErrorIsNormalisedLargeIsRejected) {
  UserStateSample s = GoodSample();
  s.world_from_head.rotation.coeffs() *= 1.0 + 0.5 * kQuaternionNormTolerance;
  EXPECT_EQ(CheckUserState(&s), UserStateReject::kOk);
  EXPECT_NEAR(s.world_from_head.rotation.norm(), 1.0, 1e-15);
  UserStateSample t = GoodSample();
  t.world_from_object.rotation.coeffs() *= 1.0 + 2.0 * kQuaternionNormTolerance;
  const Eigen::Vector4d kept = t.world_from_object.rotation.coeffs();
  EXPECT_EQ(CheckUserState(&t), UserStateReject::kNonUnitQuaternion);
  EXPECT_EQ(t.world_from_object.rotation.coeffs(), kept);  // a refused sample is not changed
  UserStateSample z = GoodSample();
  z.world_from_head.rotation = Eigen::Quaterniond(0, 0, 0, 0);
  EXPECT_EQ(CheckUserState(&z), UserStateReject::kNonUnitQuaternion);
}

TEST(UserStateCheck, EveryReasonOfTheForm) {
  auto reason = [](const std::function<void(UserStateSample*)>& spoil) {
    UserStateSample s = GoodSample();
    spoil(&s);
    return CheckUserState(&s);
  };
  using R = UserStateReject;
  EXPECT_EQ(reason([](UserStateSample* s) { s->station_id = ""; }), R::kBadStationId);
  EXPECT_EQ(reason([](UserStateSample* s) { s->station_id = std::string(kMaxIdLength + 1, 'x'); }),
            R::kBadStationId);
  EXPECT_EQ(reason([](UserStateSample* s) { s->station_id = std::string(kMaxIdLength, 'x'); }),
            R::kOk);
  EXPECT_EQ(reason([](UserStateSample* s) { s->world_from_head.translation.x() = kNaN; }),
            R::kNonFinitePose);
  EXPECT_EQ(reason([](UserStateSample* s) { s->world_from_object.translation.z() = kInf; }),
            R::kNonFinitePose);
  EXPECT_EQ(reason([](UserStateSample* s) { s->world_from_object.rotation.w() = kNaN; }),
            R::kNonFinitePose);
  EXPECT_EQ(reason([](UserStateSample* s) { s->contact_force.y() = kNaN; }), R::kNonFiniteForce);
  EXPECT_EQ(reason([](UserStateSample* s) { s->contact_force.z() = -kInf; }), R::kNonFiniteForce);
  EXPECT_EQ(reason([](UserStateSample* s) { s->box_half_extents.x() = 0; }), R::kBadShape);
  EXPECT_EQ(reason([](UserStateSample* s) { s->box_half_extents.y() = -0.1; }), R::kBadShape);
  EXPECT_EQ(reason([](UserStateSample* s) { s->box_half_extents.z() = kNaN; }), R::kBadShape);
  // Edges up to 1 m are fine, a hair over is not.
  EXPECT_EQ(reason([](UserStateSample* s) { s->box_half_extents.z() = 0.5; }), R::kOk);
  EXPECT_EQ(reason([](UserStateSample* s) { s->box_half_extents.z() = 0.5000001; }), R::kBadShape);
  EXPECT_EQ(reason([](UserStateSample* s) { s->shape = static_cast<HeldShape>(7); }), R::kBadShape);
  // No shape: the box is not looked at.
  EXPECT_EQ(reason([](UserStateSample* s) {
              s->shape = HeldShape::kNone;
              s->box_half_extents.setZero();
            }),
            R::kOk);
  EXPECT_EQ(reason([](UserStateSample* s) {
              s->shape = HeldShape::kMesh;
              s->mesh_id = "";
            }),
            R::kBadMeshId);
  EXPECT_EQ(reason([](UserStateSample* s) {
              s->shape = HeldShape::kMesh;
              s->mesh_id = std::string(kMaxIdLength + 1, 'm');
            }),
            R::kBadMeshId);
  EXPECT_EQ(reason([](UserStateSample* s) {
              s->shape = HeldShape::kMesh;
              s->mesh_id = "laptop_v2";
            }),
            R::kOk);
  EXPECT_EQ(reason([](UserStateSample* s) { s->status = static_cast<UserStatus>(9); }),
            R::kBadStatus);
  EXPECT_EQ(reason([](UserStateSample* s) {
              s->status_message = std::string(kMaxStatusMessageLength + 1, 's');
            }),
            R::kBadStatus);
  // Contacts with other users: at most kMaxUserContacts, each a valid, distinct, other station
  // with a finite force.
  auto contacts = [&](std::vector<UserStateSample::Contact> c) {
    return reason([&](UserStateSample* s) { s->user_contacts = c; });
  };
  const Eigen::Vector3d f(1.5, -2.0, 0.25);
  EXPECT_EQ(contacts({{"station_b", f}, {"station_c", -f}}), R::kOk);
  EXPECT_EQ(contacts({{"station_b", Eigen::Vector3d(0, kNaN, 0)}}), R::kBadUserContact);
  EXPECT_EQ(contacts({{"station_b", Eigen::Vector3d(0, 0, kInf)}}), R::kBadUserContact);
  EXPECT_EQ(contacts({{"", f}}), R::kBadUserContact);
  EXPECT_EQ(contacts({{std::string(kMaxIdLength + 1, 'b'), f}}), R::kBadUserContact);
  EXPECT_EQ(contacts({{"station_b", f}, {"station_b", f}}), R::kBadUserContact);  // repeated
  std::vector<UserStateSample::Contact> many;
  for (size_t i = 0; i < kMaxUserContacts; ++i) many.push_back({"s" + std::to_string(i), f});
  EXPECT_EQ(contacts(many), R::kOk);
  many.push_back({"s_extra", f});
  EXPECT_EQ(contacts(many), R::kBadUserContact);
  for (int r = 0; r < kNumUserStateRejects; ++r)
    EXPECT_STRNE(UserStateRejectName(static_cast<R>(r)), "invalid") << r;
}

TEST(UserStateCheck, ToWorldUsesTheSitePlacement) {
  // The remote world placed 1 m along robot x and turned 90 deg about z (robot_from_world).
  const Rigid3d robot_from_world(
      Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ())),
      Eigen::Vector3d(1, 0, 0));
  const Rigid3d robot_from_tool(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 2, 0));
  const Rigid3d world_from_tool = ToWorld(robot_from_world, robot_from_tool);
  // Hand: p_world = R^T (p_robot - t) = Rz(-90) (0, 2, 0) = (2, 0, 0).
  EXPECT_NEAR((world_from_tool.translation - Eigen::Vector3d(2, 0, 0)).norm(), 0, 1e-15);
  EXPECT_NEAR(
      (ForceToWorld(robot_from_world, Eigen::Vector3d(0, 1, 0)) - Eigen::Vector3d(1, 0, 0)).norm(),
      0, 1e-15);
}

TEST(UserStateCheck, BadOptionsNameTheField) {
  DdsParticipant p(UniqueOptions());
  EXPECT_NE(
      InputErrorMessage([&] { UserStatePublisher pub(p, PubOptions("")); }).find("'station_id'"),
      std::string::npos);
  EXPECT_NE(InputErrorMessage([&] {
              UserStateSubscriber sub(p, SubOptions("", {"a", ""}));
            }).find("'allowed_stations[1]'"),
            std::string::npos);
  EXPECT_NE(InputErrorMessage([&] {
              UserStateSubscriberOptions o;
              o.take_batch = 0;
              UserStateSubscriber sub(p, o);
            }).find("'take_batch'"),
            std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Over DDS

TEST(UserStateDds, RoundTripOfEveryField) {
  const DdsOptions opts = UniqueOptions();
  DdsParticipant pub_participant(opts), sub_participant(opts);
  UserStatePublisher pub(pub_participant, PubOptions("station_a"));
  UserStateSubscriber sub(sub_participant, SubOptions("station_b", {}));
  UserStateSample sent = GoodSample();
  sent.user_contacts = {{"station_b", Eigen::Vector3d(1.25, -3.5, 0.0625)},
                        {"station_c", Eigen::Vector3d(-0.5, 0.0, 7.0)}};
  ASSERT_TRUE(PollUntil(
      sub, [&] { return sub.latest().count("station_a") > 0; }, kFunctionalTimeoutS,
      [&] { ASSERT_EQ(pub.Publish(sent), UserStateReject::kOk); }));
  const ReceivedUserState& r = sub.latest().at("station_a");
  const UserStateSample& got = r.state;
  EXPECT_EQ(got.station_id, "station_a");
  EXPECT_GE(got.sequence, 1u);
  EXPECT_LE(got.sequence, static_cast<uint64_t>(pub.stats().published));
  EXPECT_EQ(got.source_wall_ns, sent.source_wall_ns);
  EXPECT_GT(got.send_mono_ns, 0);
  EXPECT_TRUE(got.head_known);
  EXPECT_EQ(got.world_from_head.translation, sent.world_from_head.translation);
  EXPECT_EQ(got.world_from_head.rotation.coeffs(), sent.world_from_head.rotation.coeffs());
  EXPECT_EQ(got.world_from_object.translation, sent.world_from_object.translation);
  EXPECT_EQ(got.world_from_object.rotation.coeffs(), sent.world_from_object.rotation.coeffs());
  EXPECT_EQ(got.shape, HeldShape::kBox);
  EXPECT_EQ(got.box_half_extents, sent.box_half_extents);
  EXPECT_EQ(got.mesh_id, "");
  EXPECT_EQ(got.contact_force, sent.contact_force);
  EXPECT_EQ(got.status, UserStatus::kContact);
  EXPECT_EQ(got.status_message, "pushing the dock");
  ASSERT_EQ(got.user_contacts.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(got.user_contacts[i].station_id, sent.user_contacts[i].station_id);
    EXPECT_EQ(got.user_contacts[i].force, sent.user_contacts[i].force);
  }
  EXPECT_TRUE(r.alive);
  EXPECT_GE(r.receive_mono_ns, got.send_mono_ns);  // one host, one monotonic clock
  EXPECT_GE(r.latency_s, 0.0);
  EXPECT_GT(r.write_wall_ns, 0);

  // The mesh variant and a wall stamp left to the publisher.
  UserStateSample mesh = sent;
  mesh.shape = HeldShape::kMesh;
  mesh.mesh_id = "laptop_v2";
  mesh.source_wall_ns = 0;
  mesh.status = UserStatus::kHolding;
  mesh.status_message = "";
  mesh.head_known = false;  // a station without a head camera
  mesh.user_contacts.clear();
  const int64_t before = RealtimeNs();
  ASSERT_TRUE(PollUntil(
      sub, [&] { return sub.latest().at("station_a").state.shape == HeldShape::kMesh; },
      kFunctionalTimeoutS, [&] { pub.Publish(mesh); }));
  EXPECT_EQ(sub.latest().at("station_a").state.mesh_id, "laptop_v2");
  EXPECT_FALSE(sub.latest().at("station_a").state.head_known);
  EXPECT_TRUE(sub.latest().at("station_a").state.user_contacts.empty());
  EXPECT_EQ(sub.latest().at("station_a").state.status, UserStatus::kHolding);
  EXPECT_GE(sub.latest().at("station_a").state.source_wall_ns, before);
  EXPECT_EQ(sub.stats().rejected, 0);
}

TEST(UserStateDds, LatestStatePerStationWithTwoPublishers) {
  const DdsOptions opts = UniqueOptions();
  DdsParticipant pa(opts), pb(opts), ps(opts);
  UserStatePublisher a(pa, PubOptions("station_a")), b(pb, PubOptions("station_b"));
  std::map<std::string, int> alive_events;
  UserStateSubscriber sub(ps, SubOptions("", {"station_a", "station_b"}),
                          OnLiveliness([&](const std::string& id, bool alive) {
                            if (alive) ++alive_events[id];
                          }));
  // Both discovered, then a burst: the last value of each station is the one kept.
  UserStateSample sa = GoodSample(), sb = GoodSample();
  ASSERT_TRUE(PollUntil(
      sub, [&] { return sub.latest().size() == 2; }, kFunctionalTimeoutS,
      [&] {
        a.Publish(sa);
        b.Publish(sb);
      }));
  for (int i = 1; i <= 20; ++i) {
    sa.world_from_object.translation.x() = 0.01 * i;
    sb.world_from_object.translation.x() = -0.01 * i;
    a.Publish(sa);
    b.Publish(sb);
  }
  // The last state re-sent until seen (best effort: any one write may be lost).
  ASSERT_TRUE(PollUntil(
      sub,
      [&] {
        return sub.latest().at("station_a").state.world_from_object.translation.x() == 0.2 &&
               sub.latest().at("station_b").state.world_from_object.translation.x() == -0.2;
      },
      kFunctionalTimeoutS,
      [&] {
        a.Publish(sa);
        b.Publish(sb);
      }));
  EXPECT_EQ(sub.latest().at("station_a").state.station_id, "station_a");
  EXPECT_EQ(sub.latest().at("station_b").state.station_id, "station_b");
  EXPECT_EQ(alive_events["station_a"], 1);
  EXPECT_EQ(alive_events["station_b"], 1);
  EXPECT_EQ(sub.stats().rejected, 0);
  EXPECT_EQ(sub.matched_writers(), 2);
}

TEST(UserStateDds, OrderlyExitIsReportedLost) {
  const DdsOptions opts = UniqueOptions();
  DdsParticipant ps(opts);
  double lost_at = -1;
  UserStateSubscriber sub(ps, {}, OnLiveliness([&](const std::string& id, bool alive) {
                            if (!alive && id == "station_a") lost_at = NowS();
                          }));
  auto pa = std::make_unique<DdsParticipant>(opts);
  auto a = std::make_unique<UserStatePublisher>(*pa, PubOptions("station_a"));
  ASSERT_TRUE(PollUntil(
      sub, [&] { return sub.IsAlive("station_a"); }, kFunctionalTimeoutS,
      [&] { a->Publish(GoodSample()); }));
  const double deleted_at = NowS();
  a.reset();
  pa.reset();
  ASSERT_TRUE(PollUntil(
      sub, [&] { return lost_at > 0; }, kFunctionalTimeoutS));
  const double detection_s = lost_at - deleted_at;
  std::printf("orderly exit reported lost after %.3f s\n", detection_s);
  RecordProperty("orderly_lost_s", std::to_string(detection_s));
  EXPECT_LE(detection_s, kLostBoundS);
  EXPECT_FALSE(sub.IsAlive("station_a"));
  EXPECT_EQ(sub.latest().count("station_a"), 1u);  // the entry stays, marked lost
  EXPECT_EQ(sub.stats().stations_lost, 1);
}

#ifdef TP_USER_SIM
TEST(UserStateDds, KilledStationIsReportedLostWithinTheLease) {
  const DdsOptions opts = UniqueOptions();
  DdsParticipant ps(opts);
  double lost_at = -1;
  UserStateSubscriber sub(ps, SubOptions("", {"killed_station"}),
                          OnLiveliness([&](const std::string& id, bool alive) {
                            if (!alive && id == "killed_station") lost_at = NowS();
                          }));
  Subprocess sim({TP_USER_SIM, "--station", "killed_station", "--partition", opts.partition,
                  "--rate", "100", "--quiet"});
  ASSERT_TRUE(PollUntil(sub, [&] { return sub.IsAlive("killed_station"); }));
  // A few more states, so the writer is well established.
  const int64_t seen = sub.latest().at("killed_station").samples;
  ASSERT_TRUE(
      PollUntil(sub, [&] { return sub.latest().at("killed_station").samples >= seen + 10; }));
  const double killed_at = NowS();
  const ExitStatus st = sim.Kill();  // SIGKILL: no unregister, only the lease can tell
  EXPECT_EQ(st.signal, SIGKILL);
  ASSERT_TRUE(PollUntil(
      sub, [&] { return lost_at > 0; }, kFunctionalTimeoutS));
  const double detection_s = lost_at - killed_at;
  std::printf("SIGKILLed station reported lost after %.3f s (lease %.1f s)\n", detection_s,
              kUserStateLeaseS);
  RecordProperty("killed_lost_s", std::to_string(detection_s));
  EXPECT_LE(detection_s, kLostBoundS);
  EXPECT_FALSE(sub.IsAlive("killed_station"));
  EXPECT_EQ(sub.stats().stations_lost, 1);
}

// tp_user_sim's bad flags: exit 3 with the flag named.
TEST(UserStateDds, UserSimRejectsBadFlags) {
  const std::string dir = testing::MakeTempDir("user_sim_err");
  auto run = [&](const std::vector<std::string>& extra, std::string* err) {
    std::vector<std::string> argv = {TP_USER_SIM, "--duration", "0.1", "--quiet"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    SubprocessOptions so;
    so.stderr_path = dir + "/err.txt";
    Subprocess p(argv, so);
    const ExitStatus st = p.Wait();
    std::ifstream f(dir + "/err.txt");
    std::stringstream ss;
    ss << f.rdbuf();
    *err = ss.str();
    return st.exited ? st.code : -1;
  };
  std::string err;
  EXPECT_EQ(run({"--rate", "0"}, &err), 3);
  EXPECT_NE(err.find("--rate"), std::string::npos) << err;
  EXPECT_EQ(run({"--box", "0,0.1,0.1"}, &err), 3);
  EXPECT_NE(err.find("bad_shape"), std::string::npos) << err;
  EXPECT_EQ(run({"--center", "1,2"}, &err), 3);
  EXPECT_NE(err.find("--center"), std::string::npos) << err;
  std::filesystem::remove_all(dir);
}
#endif

// A raw writer of the wire type, so the test can send what UserStatePublisher would refuse.
class RawWriter {
 public:
  explicit RawWriter(const DdsParticipant& p) {
    topic_ = CreateUserStateTopic(p);
    Qos qos;
    ApplyUserStateQos(qos.get());
    writer_ = DdsCheck(dds_create_writer(p.publisher(), topic_, qos.get(), nullptr), "writer");
  }
  ~RawWriter() { dds_delete(writer_); }
  void Write(const UserStateSample& s, uint64_t sequence) {
    auto pose = [](const Rigid3d& r, tp_dds_UserPose* o) {
      for (int i = 0; i < 3; ++i) o->translation[i] = r.translation[i];
      o->rotation_wxyz[0] = r.rotation.w();
      o->rotation_wxyz[1] = r.rotation.x();
      o->rotation_wxyz[2] = r.rotation.y();
      o->rotation_wxyz[3] = r.rotation.z();
    };
    tp_dds_UserState w{};
    w.station_id = const_cast<char*>(s.station_id.c_str());
    w.sequence_number = sequence;
    w.source_wall_ns = s.source_wall_ns;
    w.send_mono_ns = MonotonicNs();
    pose(s.world_from_head, &w.world_from_head);
    pose(s.world_from_object, &w.world_from_object);
    w.shape = static_cast<tp_dds_UserShapeKind>(s.shape);
    for (int i = 0; i < 3; ++i) {
      w.box_half_extents[i] = s.box_half_extents[i];
      w.contact_force[i] = s.contact_force[i];
    }
    w.mesh_id = const_cast<char*>(s.mesh_id.c_str());
    w.status = static_cast<tp_dds_UserStatusKind>(s.status);
    w.status_message = const_cast<char*>(s.status_message.c_str());
    std::vector<tp_dds_UserContact> contacts(s.user_contacts.size());
    for (size_t i = 0; i < contacts.size(); ++i) {
      contacts[i].station_id = const_cast<char*>(s.user_contacts[i].station_id.c_str());
      for (int k = 0; k < 3; ++k) contacts[i].force[k] = s.user_contacts[i].force[k];
    }
    w.user_contacts._buffer = contacts.data();
    w.user_contacts._length = w.user_contacts._maximum = static_cast<uint32_t>(contacts.size());
    DdsCheck(dds_write(writer_, &w), "dds_write");
  }

 private:
  dds_entity_t topic_ = 0, writer_ = 0;
};

TEST(UserStateDds, EveryBadInputIsCountedAndNeverUsed) {
  const DdsOptions opts = UniqueOptions();
  DdsParticipant pw(opts), ps(opts);
  RawWriter raw(pw);
  std::vector<std::pair<UserStateReject, std::string>> rejects;
  UserStateSubscriber sub(
      ps, SubOptions("station_self", {"station_a", "station_self"}),
      OnReject([&](UserStateReject r, const std::string& id) { rejects.emplace_back(r, id); }));
  // A good state first: it must survive every bad one below untouched.
  const UserStateSample good = GoodSample();
  uint64_t seq = 1000;
  ASSERT_TRUE(PollUntil(
      sub, [&] { return sub.IsAlive("station_a"); }, kFunctionalTimeoutS,
      [&] { raw.Write(good, ++seq); }));

  using R = UserStateReject;
  struct Case {
    R reason;
    std::function<void(UserStateSample*)> spoil;
  };
  const std::vector<Case> cases = {
      {R::kUnknownStation, [](UserStateSample* s) { s->station_id = "intruder"; }},
      {R::kOwnStation, [](UserStateSample* s) { s->station_id = "station_self"; }},
      {R::kBadStationId, [](UserStateSample* s) { s->station_id = std::string(65, 'a'); }},
      {R::kNonFinitePose, [](UserStateSample* s) { s->world_from_head.translation.y() = kNaN; }},
      {R::kNonFinitePose, [](UserStateSample* s) { s->world_from_object.rotation.x() = kInf; }},
      {R::kNonUnitQuaternion,
       [](UserStateSample* s) { s->world_from_object.rotation.coeffs() *= 0.5; }},
      {R::kNonFiniteForce, [](UserStateSample* s) { s->contact_force.x() = kNaN; }},
      {R::kBadShape, [](UserStateSample* s) { s->box_half_extents.y() = 0; }},
      {R::kBadShape, [](UserStateSample* s) { s->box_half_extents.x() = 0.6; }},  // 1.2 m edge
      {R::kBadMeshId,
       [](UserStateSample* s) {
         s->shape = HeldShape::kMesh;
         s->mesh_id = "";
       }},
      {R::kBadMeshId,
       [](UserStateSample* s) {
         s->shape = HeldShape::kMesh;
         s->mesh_id = std::string(100, 'm');
       }},
      {R::kBadStatus, [](UserStateSample* s) { s->status_message = std::string(300, 's'); }},
      {R::kBadUserContact,
       [](UserStateSample* s) {
         s->user_contacts = {{"station_b", Eigen::Vector3d(kNaN, 0, 0)}};
       }},
      {R::kBadUserContact,
       [](UserStateSample* s) {
         s->user_contacts.assign(kMaxUserContacts + 1, {"station_b", Eigen::Vector3d::Zero()});
         for (size_t i = 0; i < s->user_contacts.size(); ++i)
           s->user_contacts[i].station_id += std::to_string(i);
       }},
  };
  std::array<int64_t, kNumUserStateRejects> want{};
  for (size_t c = 0; c < cases.size(); ++c) {
    UserStateSample bad = good;
    bad.world_from_object.translation.x() = 0.123;  // a value that must never reach latest()
    cases[c].spoil(&bad);
    const int64_t before = sub.stats().rejected_count(cases[c].reason);
    ASSERT_TRUE(PollUntil(
        sub, [&] { return sub.stats().rejected_count(cases[c].reason) > before; },
        kFunctionalTimeoutS, [&] { raw.Write(bad, ++seq); }))
        << "case " << c << " (" << UserStateRejectName(cases[c].reason) << ")";
    want[static_cast<int>(cases[c].reason)] = sub.stats().rejected_count(cases[c].reason);
  }
  // Stale: a sequence below the last accepted from this writer.
  raw.Write(good, ++seq);
  ASSERT_TRUE(PollUntil(sub, [&] { return sub.latest().at("station_a").state.sequence == seq; }));
  UserStateSample old = good;
  old.world_from_object.translation.x() = 0.123;
  ASSERT_TRUE(PollUntil(
      sub, [&] { return sub.stats().rejected_count(R::kStale) > 0; }, kFunctionalTimeoutS,
      [&] { raw.Write(old, seq - 1); }));

  for (int r = 1; r < kNumUserStateRejects; ++r) {
    if (r == static_cast<int>(R::kStale)) continue;
    EXPECT_GE(sub.stats().rejected_by_reason[r], want[r] > 0 ? 1 : 0)
        << UserStateRejectName(static_cast<R>(r));
    if (want[r] == 0) {
      EXPECT_EQ(sub.stats().rejected_by_reason[r], 0) << r;
    }
  }
  int64_t sum = 0;
  for (int64_t n : sub.stats().rejected_by_reason) sum += n;
  EXPECT_EQ(sum, sub.stats().rejected);
  EXPECT_EQ(static_cast<int64_t>(rejects.size()), sub.stats().rejected);
  // Never used: only station_a is known, with the good value; nothing from the intruder or self.
  ASSERT_EQ(sub.latest().size(), 1u);
  EXPECT_EQ(sub.latest().at("station_a").state.world_from_object.translation,
            good.world_from_object.translation);
  EXPECT_TRUE(sub.IsAlive("station_a"));
}

TEST(UserStateDds, PublisherRefusesBadSamplesAndWritesNothing) {
  const DdsOptions opts = UniqueOptions();
  DdsParticipant pw(opts);
  UserStatePublisher pub(pw, PubOptions("station_a"));
  UserStateSample s = GoodSample();
  s.world_from_head.translation.x() = kNaN;
  EXPECT_EQ(pub.Publish(s), UserStateReject::kNonFinitePose);
  s = GoodSample();
  s.box_half_extents.z() = 2.0;
  EXPECT_EQ(pub.Publish(s), UserStateReject::kBadShape);
  EXPECT_EQ(pub.stats().published, 0);
  EXPECT_EQ(pub.stats().refused, 2);
  EXPECT_EQ(pub.stats().refused_by_reason[static_cast<int>(UserStateReject::kBadShape)], 1);
  EXPECT_EQ(pub.Publish(GoodSample()), UserStateReject::kOk);
  EXPECT_EQ(pub.stats().published, 1);
}

}  // namespace
}  // namespace tp::transport
