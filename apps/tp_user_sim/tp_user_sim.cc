// tp_user_sim: publishes one synthetic local user on tp_user_state (transport/user_state.h), so the
// remote view (tp_remote_view) and the stations can be run without a real station. The held object
// is a box whose centre moves on a horizontal circle (or stays put with --radius 0) and turns with
// it; the head sits at a fixed offset from the circle's centre and looks at the object. Poses are
// in the remote world frame (docking_remote.yaml's: the dock's bottom centre at (0, 0.05, 0.75)).
//
//   tp_user_sim --station station_a --duration 10
//   tp_user_sim --station station_b --center 0.2,-0.05,0.95 --radius 0 --rate 1000 --json
//
// Exit codes: 0 done, 2 usage, 3 bad input (a flag value out of range, named on stderr).
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <thread>

#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "transport/user_state.h"

using namespace tp;
using namespace tp::transport;

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

Eigen::Vector3d ParseVector(const std::string& text, const std::string& flag) {
  const std::vector<std::string> items = SplitList(text);
  TP_THROW_UNLESS(items.size() == 3, flag << " = '" << text << "': expected X,Y,Z");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    try {
      size_t used = 0;
      v[i] = std::stod(items[i], &used);
      TP_THROW_UNLESS(used == items[i].size(), flag << " = '" << text << "': not a number");
    } catch (const std::logic_error&) {
      TP_THROW(flag << " = '" << text << "': not a number");
    }
  }
  TP_THROW_UNLESS(v.allFinite(), flag << " = '" << text << "': not finite");
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  ArgParser args("tp_user_sim", "Publishes a synthetic local user's state on tp_user_state.");
  DdsOptions dds;
  std::string station = "sim_user", center_text = "-0.1,-0.1,0.92", box_text = "0.165,0.115,0.01",
              head_text = "0,-0.35,0.13";
  double rate_hz = 100, duration = 0, radius = 0.08, period = 4.0, force = 0;
  bool json = false, quiet = false;
  args.AddString("--station", &station, "ID", "station id to publish under");
  args.AddDouble("--rate", &rate_hz, "HZ", "publish rate (1..10000)");
  args.AddDouble("--duration", &duration, "S", "seconds to publish (0: until a signal)");
  args.AddString("--center", &center_text, "X,Y,Z", "centre of the object's circle, world m");
  args.AddDouble("--radius", &radius, "M", "circle radius (0: the object stays at the centre)");
  args.AddDouble("--period", &period, "S", "seconds per turn");
  args.AddString("--box", &box_text, "HX,HY,HZ", "held box half extents (m)");
  args.AddString("--head", &head_text, "DX,DY,DZ", "head position relative to the centre (m)");
  args.AddDouble("--force", &force, "N", "contact force magnitude (world -z); > 0: status contact");
  args.AddInt("--domain", &dds.domain_id, "ID", "DDS domain id");
  args.AddString("--partition", &dds.partition, "NAME", "DDS partition");
  args.AddString("--config", &dds.config, "XML|URI",
                 "Cyclone configuration (default: $CYCLONEDDS_URI, else loopback)");
  args.AddFlag("--json", &json, "print a JSON summary on stdout at the end");
  args.AddFlag("--quiet", &quiet, "nothing on stderr but errors");
  if (int code = args.Parse(argc, argv); code >= 0) return code;

  return RunWithExitCodes("tp_user_sim", [&]() -> int {
    TP_THROW_UNLESS(rate_hz >= 1 && rate_hz <= 10000,
                    "--rate = " << rate_hz << ": must lie in [1, 10000]");
    TP_THROW_UNLESS(duration >= 0, "--duration = " << duration << ": must be >= 0");
    TP_THROW_UNLESS(radius >= 0 && radius <= 10,
                    "--radius = " << radius << ": must lie in [0, 10]");
    TP_THROW_UNLESS(period > 0, "--period = " << period << ": must be > 0");
    TP_THROW_UNLESS(std::isfinite(force), "--force: not finite");
    const Eigen::Vector3d center = ParseVector(center_text, "--center");
    const Eigen::Vector3d half = ParseVector(box_text, "--box");
    const Eigen::Vector3d head_offset = ParseVector(head_text, "--head");
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);

    DdsParticipant participant(dds);
    UserStatePublisherOptions po;
    po.station_id = station;
    UserStatePublisher pub(participant, po);
    UserStateSample s;
    s.shape = HeldShape::kBox;
    s.box_half_extents = half;
    s.status = force > 0 ? UserStatus::kContact : UserStatus::kHolding;
    s.contact_force = Eigen::Vector3d(0, 0, -force);
    // The sample is checked once up front, so a bad --box is a clear error, not silence.
    {
      UserStateSample probe = s;
      probe.station_id = station;
      const UserStateReject r = CheckUserState(&probe);
      TP_THROW_UNLESS(r == UserStateReject::kOk,
                      "the user state is refused: " << UserStateRejectName(r) << " (check --box)");
    }
    if (!quiet)
      std::fprintf(stderr, "tp_user_sim: '%s' at %.0f Hz, %s, domain %d, partition '%s'\n",
                   station.c_str(), rate_hz, participant.config_source().c_str(), dds.domain_id,
                   dds.partition.c_str());
    const int64_t start = MonotonicNs();
    const int64_t period_ns = static_cast<int64_t>(1e9 / rate_hz);
    int64_t next = start;
    int64_t published = 0;
    while (!g_stop) {
      const double t = static_cast<double>(MonotonicNs() - start) * 1e-9;
      if (duration > 0 && t >= duration) break;
      const double phase = 2 * M_PI * t / period;
      const Eigen::Vector3d p =
          center + radius * Eigen::Vector3d(std::cos(phase), std::sin(phase), 0);
      s.world_from_object = Rigid3d(
          Eigen::Quaterniond(Eigen::AngleAxisd(radius > 0 ? phase : 0.0, Eigen::Vector3d::UnitZ())),
          p);
      s.world_from_head = LookAt(center + head_offset, p, Eigen::Vector3d::UnitZ());
      s.source_wall_ns = 0;  // Publish stamps it
      if (pub.Publish(s) == UserStateReject::kOk) ++published;
      next += period_ns;
      const int64_t now = MonotonicNs();
      if (next > now) {
        std::this_thread::sleep_for(std::chrono::nanoseconds(next - now));
      } else {
        next = now;  // fell behind (a stalled machine): no burst to catch up
      }
    }
    if (json) {
      Json j;
      j["station"] = station;
      j["published"] = published;
      j["seconds"] = static_cast<double>(MonotonicNs() - start) * 1e-9;
      j["matched_readers"] = pub.matched_readers();
      std::printf("%s\n", DumpJson(j).c_str());
    }
    if (!quiet) std::fprintf(stderr, "tp_user_sim: published %lld states\n", (long long)published);
    return kExitOk;
  });
}
