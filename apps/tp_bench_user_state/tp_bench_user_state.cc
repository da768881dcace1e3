// tp_bench_user_state: the user-state latency on loopback (issue 19 part 1; target p95 <= 5 ms)
// against Cyclone's own ddsperf, every side in its own process, in the same run. A benchmark
// program, not a test: it prints JSON (--json) and asserts nothing.
//
// Per rate (default 100 Hz and 1 kHz), for --seconds each:
//   one_way    a child process publishes tp_user_state (UserStatePublisher) at the rate; this
//              process takes it (UserStateSubscriber, waitset): latency = take - send on
//              CLOCK_MONOTONIC (one host, one clock). "Publish to use at the other station".
//   ping_pong  this process publishes at the rate, a child echoes every state it takes back on
//              another partition; latency = (round trip) / 2: the form ddsperf reports.
//   ddsperf    `ddsperf -u ping R size S waitset` against `ddsperf -u pong waitset`: best effort,
//              keep-last 1, the KS topic with S = our serialised sample size; ddsperf reports the
//              round trip / 2 as percentiles per second (50%, 90%, 99%, max): we report the median
//              over seconds of each (the first second, discovery, skipped), and give ours the
//              same way (per_second_median) besides the percentiles over all samples.
// The first 0.5 s of each measurement are skipped (discovery and warm-up) for ours; ddsperf's first
// second likewise. With --pin the measuring side runs on CPU 0 and the other on CPU 1 (taskset),
// for ours and ddsperf alike.
//
// Every process, ddsperf included, uses the same Cyclone configuration: $CYCLONEDDS_URI if set,
// else the embedded loopback one (written to a temporary file for the children and ddsperf).
//
//   tp_bench_user_state --json > out/bench/user_state.json
//   tp_bench_user_state --rates 100 --seconds 3 --no-ddsperf
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>

#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/stats.h"
#include "core/subprocess.h"
#include "transport/user_state.h"

using namespace tp;
using namespace tp::transport;

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

constexpr double kWarmUpS = 0.5;

bool g_pin = false;
std::vector<std::string> Pinned(int cpu, std::vector<std::string> args) {
  if (!g_pin) return args;
  args.insert(args.begin(), {"taskset", "-c", std::to_string(cpu)});
  return args;
}

std::string SelfPath() {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  TP_CHECK(n > 0);
  buf[n] = 0;
  return buf;
}

std::string ReadFile(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

double NowS() { return static_cast<double>(MonotonicNs()) * 1e-9; }

// The state every side sends: a box-holding user, like tp_user_sim's.
UserStateSample BenchSample() {
  UserStateSample s;
  s.world_from_head = LookAt(Eigen::Vector3d(-0.1, -0.45, 1.05), Eigen::Vector3d(-0.1, -0.1, 0.9),
                             Eigen::Vector3d::UnitZ());
  s.world_from_object = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.1, -0.1, 0.9));
  s.shape = HeldShape::kBox;
  s.box_half_extents = Eigen::Vector3d(0.165, 0.115, 0.01);
  s.status = UserStatus::kHolding;
  return s;
}

// Serialised size (XCDR1, what ddsperf's "size" should match) of a tp_dds_UserState with these
// strings: encapsulation header, then each member at its natural alignment.
size_t SerializedSize(const std::string& station, const std::string& mesh,
                      const std::string& message) {
  size_t n = 0;  // offsets are relative to the data after the 4-byte encapsulation header
  auto align = [&](size_t a) { n = (n + a - 1) / a * a; };
  auto str = [&](const std::string& s) {
    align(4);
    n += 4 + s.size() + 1;
  };
  str(station);
  align(8);
  n += 8 + 8 + 8;  // sequence_number, source_wall_ns, send_mono_ns
  n += 2 * 7 * 8;  // two poses
  n += 4;          // shape
  align(8);
  n += 3 * 8;  // box_half_extents
  str(mesh);
  align(8);
  n += 3 * 8;  // contact_force
  n += 4;      // status
  str(message);
  align(4);
  n += 4;  // user_contacts: an empty sequence (its length)
  return 4 + n;
}

// Waits until `done` or the timeout, polling the subscriber.
bool WaitFor(UserStateSubscriber& sub, const std::function<bool()>& done, double timeout_s) {
  const double end = NowS() + timeout_s;
  while (NowS() < end && !g_stop) {
    if (done()) return true;
    sub.Poll(0.01);
  }
  return done();
}

// ---------------------------------------------------------------------------------------------
// Child roles

// Publishes at `rate` for `seconds` (after a reader matched, up to 10 s); prints the count.
int RunPublisher(const DdsOptions& dds, const std::string& station, double rate, double seconds) {
  DdsParticipant participant(dds);
  UserStatePublisherOptions po;
  po.station_id = station;
  UserStatePublisher pub(participant, po);
  const double wait_end = NowS() + 10.0;
  while (seconds > 0 && pub.matched_readers() == 0 && NowS() < wait_end && !g_stop)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  UserStateSample s = BenchSample();
  const int64_t period = static_cast<int64_t>(1e9 / rate);
  const int64_t start = MonotonicNs();
  int64_t next = start, count = 0;
  while (!g_stop && (seconds <= 0 || MonotonicNs() - start < static_cast<int64_t>(seconds * 1e9))) {
    s.world_from_object.translation.x() = -0.1 + 1e-3 * static_cast<double>(count % 100);
    if (pub.Publish(s) == UserStateReject::kOk) ++count;
    next += period;
    const int64_t now = MonotonicNs();
    if (next > now)
      std::this_thread::sleep_for(std::chrono::nanoseconds(next - now));
    else
      next = now;
  }
  std::printf("%lld\n", static_cast<long long>(count));
  return kExitOk;
}

// Takes on `ping` partition, writes every state back on `pong` at once, for `seconds`.
int RunEcho(const DdsOptions& ping, const DdsOptions& pong, double seconds) {
  DdsParticipant sub_participant(ping), pub_participant(pong);
  UserStatePublisherOptions po;
  po.station_id = "echo";
  UserStatePublisher pub(pub_participant, po);
  UserStateCallbacks cb;
  cb.on_state = [&](const ReceivedUserState& r) { pub.Publish(r.state); };
  UserStateSubscriber sub(sub_participant, {}, cb);
  const double end = NowS() + seconds;
  while (!g_stop && NowS() < end) sub.Poll(0.05);
  return kExitOk;
}

// ---------------------------------------------------------------------------------------------
// Measurements

struct Latency {
  std::vector<double> us;             // every sample after the warm-up
  std::vector<double> window_p50_us;  // per 1 s window
  std::vector<double> window_p99_us;
  std::vector<double> window_max_us;
  int64_t sent = 0, received = 0;

  void AddWindowed(double t_s, double value_us, double* window_start, std::vector<double>* window) {
    if (*window_start < 0) *window_start = t_s;
    if (t_s - *window_start >= 1.0) CloseWindow(window, window_start, t_s);
    window->push_back(value_us);
    us.push_back(value_us);
  }
  void CloseWindow(std::vector<double>* window, double* window_start, double t_s) {
    if (!window->empty()) {
      window_p50_us.push_back(Percentile(*window, 0.5));
      window_p99_us.push_back(Percentile(*window, 0.99));
      window_max_us.push_back(*std::max_element(window->begin(), window->end()));
    }
    window->clear();
    *window_start = t_s;
  }
  Json ToJsonReport() const {
    Json j;
    j["n"] = us.size();
    j["sent"] = sent;
    j["received"] = received;
    j["p50_us"] = Percentile(us, 0.5);
    j["p90_us"] = Percentile(us, 0.9);
    j["p95_us"] = Percentile(us, 0.95);
    j["p99_us"] = Percentile(us, 0.99);
    j["max_us"] = us.empty() ? NAN : *std::max_element(us.begin(), us.end());
    Json w;
    w["p50_us"] = Percentile(window_p50_us, 0.5);
    w["p99_us"] = Percentile(window_p99_us, 0.5);
    w["max_us"] = Percentile(window_max_us, 0.5);
    w["windows"] = window_p50_us.size();
    j["per_second_median"] = w;
    return j;
  }
};

std::vector<std::string> DdsArgs(const DdsOptions& dds) {
  return {"--domain", std::to_string(dds.domain_id), "--partition", dds.partition};
}

Latency MeasureOneWay(const DdsOptions& dds, double rate, double seconds) {
  DdsParticipant participant(dds);
  Latency lat;
  std::vector<double> window;
  double window_start = -1, first_t = -1;
  UserStateCallbacks cb;
  cb.on_state = [&](const ReceivedUserState& r) {
    ++lat.received;
    const double t = NowS();
    if (first_t < 0) first_t = t;
    if (t - first_t < kWarmUpS) return;
    lat.AddWindowed(t, r.latency_s * 1e6, &window_start, &window);
  };
  UserStateSubscriberOptions so;
  so.allowed_stations = {"bench_pub"};
  UserStateSubscriber sub(participant, so, cb);
  const std::string out = "/tmp/tp_bench_user_state_pub_" + std::to_string(getpid()) + ".txt";
  std::vector<std::string> argv = {
      SelfPath(),           "--role",    "publish",
      "--station",          "bench_pub", "--rate",
      std::to_string(rate), "--seconds", std::to_string(seconds + kWarmUpS)};
  for (const std::string& a : DdsArgs(dds)) argv.push_back(a);
  Subprocess child(Pinned(1, argv), SubprocessOptions{out, "/dev/null", false, true});
  ExitStatus st;
  while (!g_stop && !child.TryWait(&st)) sub.Poll(0.05);
  // Whatever is still in flight.
  for (int i = 0; i < 5; ++i) sub.Poll(0.02);
  lat.CloseWindow(&window, &window_start, NowS());
  std::istringstream in(ReadFile(out));
  std::remove(out.c_str());
  in >> lat.sent;
  return lat;
}

Latency MeasurePingPong(const DdsOptions& dds, double rate, double seconds) {
  DdsOptions ping = dds, pong = dds;
  ping.partition = dds.partition + "_ping";
  pong.partition = dds.partition + "_pong";
  DdsParticipant pub_participant(ping), sub_participant(pong);
  UserStatePublisherOptions po;
  po.station_id = "bench_ping";
  UserStatePublisher pub(pub_participant, po);
  Latency lat;
  std::vector<double> window;
  double window_start = -1, start_t = -1;
  UserStateCallbacks cb;
  cb.on_state = [&](const ReceivedUserState& r) {
    ++lat.received;
    const double t = NowS();
    if (start_t < 0 || t - start_t < kWarmUpS) return;
    // source_wall_ns carries this process's CLOCK_MONOTONIC send time here (benchmark only).
    const double half_rtt_us =
        static_cast<double>(MonotonicNs() - r.state.source_wall_ns) * 1e-3 / 2;
    lat.AddWindowed(t, half_rtt_us, &window_start, &window);
  };
  UserStateSubscriber sub(sub_participant, {}, cb);
  std::vector<std::string> argv = {SelfPath(), "--role", "echo", "--seconds",
                                   std::to_string(seconds + kWarmUpS + 12)};
  for (const std::string& a : DdsArgs(dds)) argv.push_back(a);
  Subprocess child(Pinned(1, argv), SubprocessOptions{"/dev/null", "/dev/null", false, true});
  // Both directions matched; then one state through, so the echo's writer is known here.
  UserStateSample s = BenchSample();
  TP_CHECK(WaitFor(
               sub, [&] { return pub.matched_readers() > 0 && sub.matched_writers() > 0; }, 10.0) ||
           g_stop);
  TP_CHECK(WaitFor(
               sub,
               [&] {
                 s.source_wall_ns = MonotonicNs();
                 pub.Publish(s);
                 return lat.received > 0;
               },
               10.0) ||
           g_stop);
  lat.received = 0;
  const int64_t period = static_cast<int64_t>(1e9 / rate);
  const int64_t start = MonotonicNs();
  start_t = NowS();
  const int64_t end = start + static_cast<int64_t>((seconds + kWarmUpS) * 1e9);
  int64_t next = start;
  while (!g_stop && MonotonicNs() < end) {
    const int64_t now = MonotonicNs();
    if (now >= next) {
      s.source_wall_ns = now;
      if (pub.Publish(s) == UserStateReject::kOk) ++lat.sent;
      next += period;
      if (next < now) next = now;
    }
    sub.Poll(std::max<int64_t>(0, next - MonotonicNs()) * 1e-9);
  }
  for (int i = 0; i < 5; ++i) sub.Poll(0.02);
  lat.CloseWindow(&window, &window_start, NowS());
  child.Terminate(2.0);
  return lat;
}

// ddsperf ping/pong at `rate` with `size`-byte KS samples, best effort; the per-second lines.
Json MeasureDdsperf(int domain, double rate, size_t size, double seconds) {
  const std::string out = "/tmp/tp_bench_user_state_ddsperf_" + std::to_string(getpid()) + ".txt";
  const int dur = static_cast<int>(std::ceil(seconds + 1.0));
  char rate_text[32];
  std::snprintf(rate_text, sizeof(rate_text), "%gHz", rate);
  {
    Subprocess pong(Pinned(1, {"ddsperf", "-u", "-i", std::to_string(domain), "-D",
                               std::to_string(dur + 2), "pong", "waitset"}),
                    SubprocessOptions{"/dev/null", "/dev/null", false, true});
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    Subprocess ping(
        Pinned(0, {"ddsperf", "-u", "-i", std::to_string(domain), "-D", std::to_string(dur), "ping",
                   rate_text, "size", std::to_string(size), "waitset"}),
        SubprocessOptions{out, "/dev/null", false, true});
    ping.Wait();
    pong.Terminate(2.0);
  }
  const std::string text = ReadFile(out);
  std::remove(out.c_str());
  const std::regex line(
      R"(size (\d+) mean ([0-9.]+)us min [0-9.]+us 50% ([0-9.]+)us 90% ([0-9.]+)us 99% ([0-9.]+)us max ([0-9.]+)us cnt (\d+))");
  std::vector<double> p50, p90, p99, mx;
  int64_t cnt = 0;
  int64_t reported_size = 0;
  bool first = true;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), line); it != std::sregex_iterator();
       ++it) {
    if (first) {
      first = false;
      continue;
    }
    reported_size = std::stoll((*it)[1]);
    p50.push_back(std::stod((*it)[3]));
    p90.push_back(std::stod((*it)[4]));
    p99.push_back(std::stod((*it)[5]));
    mx.push_back(std::stod((*it)[6]));
    cnt += std::stoll((*it)[7]);
  }
  Json j;
  j["size"] = reported_size;
  j["roundtrips"] = cnt;
  j["windows"] = p50.size();
  Json w;
  w["p50_us"] = Percentile(p50, 0.5);
  w["p90_us"] = Percentile(p90, 0.5);
  w["p99_us"] = Percentile(p99, 0.5);
  w["max_us"] = Percentile(mx, 0.5);
  j["per_second_median"] = w;
  j["max_us"] = mx.empty() ? NAN : *std::max_element(mx.begin(), mx.end());
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  ArgParser args("tp_bench_user_state",
                 "User-state latency on loopback (publish -> take, ping-pong) against ddsperf.");
  DdsOptions dds;
  dds.domain_id = 19;
  dds.partition = "tp_bench_user_state_" + std::to_string(getpid());
  std::string rates_text = "100,1000", role, station = "bench_pub";
  double seconds = 5, rate = 100;
  bool json = false, no_ddsperf = false, pin = false;
  args.AddString("--rates", &rates_text, "HZ,HZ", "publish rates to measure");
  args.AddDouble("--seconds", &seconds, "S", "seconds per measurement (after a 0.5 s warm-up)");
  args.AddInt("--domain", &dds.domain_id, "ID", "DDS domain (ours and ddsperf)");
  args.AddString("--partition", &dds.partition, "NAME", "DDS partition (ours)");
  args.AddFlag("--no-ddsperf", &no_ddsperf, "skip the ddsperf peer");
  args.AddFlag("--pin", &pin, "pin the measuring side to CPU 0, the other to CPU 1 (taskset)");
  args.AddFlag("--json", &json, "print the JSON report on stdout");
  args.AddString("--station", &station, "ID", "internal: the publishing child's station id");
  args.AddDouble("--rate", &rate, "HZ", "internal: the publishing child's rate");
  args.AddString("--role", &role, "publish|echo", "internal: a child process's role");
  if (int code = args.Parse(argc, argv); code >= 0) return code;

  return RunWithExitCodes("tp_bench_user_state", [&]() -> int {
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    TP_THROW_UNLESS(seconds >= 0 && std::isfinite(seconds),
                    "--seconds = " << seconds << ": must be >= 0");
    TP_THROW_UNLESS(rate >= 1 && rate <= 10000, "--rate = " << rate << ": must lie in [1, 10000]");
    if (role == "publish") return RunPublisher(dds, station, rate, seconds);
    if (role == "echo") {
      DdsOptions ping = dds, pong = dds;
      ping.partition = dds.partition + "_ping";
      pong.partition = dds.partition + "_pong";
      return RunEcho(ping, pong, seconds);
    }
    TP_THROW_UNLESS(role.empty(), "--role '" << role << "': must be publish or echo");
    g_pin = pin;
    std::vector<double> rates;
    for (const std::string& r : SplitList(rates_text)) {
      double v = 0;
      try {
        v = std::stod(r);
      } catch (const std::logic_error&) {
        TP_THROW("--rates: '" << r << "' is not a number");
      }
      TP_THROW_UNLESS(v >= 1 && v <= 10000, "--rates: " << v << " must lie in [1, 10000]");
      rates.push_back(v);
    }
    TP_THROW_UNLESS(!rates.empty(), "--rates: empty");
    TP_THROW_UNLESS(seconds > 0, "--seconds must be > 0 for a measurement");
    // One configuration for every process.
    std::string config_path;
    const char* env = std::getenv("CYCLONEDDS_URI");
    if (env == nullptr || env[0] == '\0') {
      config_path = "/tmp/tp_bench_user_state_" + std::to_string(getpid()) + ".xml";
      std::ofstream(config_path) << EmbeddedLoopbackConfig();
      setenv("CYCLONEDDS_URI", ("file://" + config_path).c_str(), 1);
    }
    const bool have_ddsperf = !no_ddsperf && RunShell("command -v ddsperf >/dev/null 2>&1") == 0;
    const size_t size = SerializedSize("bench_pub", "", "");
    Json report;
    report["config"] = std::getenv("CYCLONEDDS_URI");
    report["domain"] = dds.domain_id;
    report["pinned"] = pin;
    report["seconds"] = seconds;
    report["serialized_size"] = size;
    report["target_p95_ms"] = 5.0;
    report["ddsperf"] = have_ddsperf ? "ddsperf -u ping R size S waitset / ddsperf -u pong waitset"
                                     : (no_ddsperf ? "skipped (--no-ddsperf)" : "not found");
    Json rows = Json::array();
    for (double r : rates) {
      Json row;
      row["rate_hz"] = r;
      const Latency one = MeasureOneWay(dds, r, seconds);
      row["one_way"] = one.ToJsonReport();
      const Latency pp = MeasurePingPong(dds, r, seconds);
      row["ping_pong_half_rtt"] = pp.ToJsonReport();
      if (have_ddsperf) row["ddsperf_half_rtt"] = MeasureDdsperf(dds.domain_id, r, size, seconds);
      row["one_way_p95_meets_target"] = Percentile(one.us, 0.95) <= 5000.0;
      std::fprintf(stderr,
                   "tp_bench_user_state: %g Hz: one-way p50 %.0f p95 %.0f max %.0f us (%lld/%lld); "
                   "ping-pong/2 p50 %.0f p99 %.0f us",
                   r, Percentile(one.us, 0.5), Percentile(one.us, 0.95),
                   one.us.empty() ? NAN : *std::max_element(one.us.begin(), one.us.end()),
                   (long long)one.received, (long long)one.sent, Percentile(pp.us, 0.5),
                   Percentile(pp.us, 0.99));
      if (have_ddsperf) {
        const Json& d = row["ddsperf_half_rtt"]["per_second_median"];
        std::fprintf(stderr, "; ddsperf/2 p50 %s p99 %s us", DumpJson(d["p50_us"]).c_str(),
                     DumpJson(d["p99_us"]).c_str());
      }
      std::fprintf(stderr, "\n");
      rows.push_back(row);
      if (g_stop) break;
    }
    report["rates"] = rows;
    if (!config_path.empty()) std::remove(config_path.c_str());
    if (json) std::printf("%s\n", DumpJson(report).c_str());
    return kExitOk;
  });
}
