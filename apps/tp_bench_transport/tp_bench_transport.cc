// tp_bench_transport: the transport's numbers, each against a peer measured in the same run.
//
//  codec      per region size (1k, 10k, 60k, 250k synthetic scan points, 1 mm): bytes per point and
//             encode / decode time per point for quantised+zstd, quantised+lz4, quantised only, raw
//             float xyz+rgb, and Draco (libdraco, positions quantised to a step <= 1 mm, 8-bit
//             colour; speed 5 and 10) on the same regions; one core, median of --reps runs.
//             Draco's times are given with and without the point-by-point copies between our
//             arrays and its PointCloud (and the copies alone).
//  recorded   with --regions DIR: the same codecs on the regions tp_acquire really emitted
//             (tp_acquire --ply DIR writes them), per region and aggregated.
//  latency    publish-to-take between two processes on loopback, as a ping-pong (our region sample
//  of
//             the zstd-encoded size, region QoS: best-effort, keep-last 1): round trip / 2, p50,
//             p99; then `ddsperf -u ping size S waitset` / `ddsperf -u pong waitset` (our
//             subscriber is waitset-driven too) with S the same serialised size, and the ratio ours
//             / ddsperf; and ddsperf in its default listener mode for reference. The codec's time
//             is reported separately (codec section).
//  throughput a publisher writing as fast as it can to a subscriber process (reliable keep-all, as
//             ddsperf's default; region ids cycling over 64 instances); what arrives, samples/s and
//             MB/s; then `ddsperf pub size S` / `ddsperf sub waitset` (median of per-second rates).
//  late join  a publisher child publishes rig + a 250k-point background; a station joining 0.5 s
//             later: time until it holds both (3 runs).
//  dead node  a publisher child is SIGKILLed: time until the station declares it dead (3 runs).
//
// All processes, ddsperf included, use the same Cyclone configuration: $CYCLONEDDS_URI if set,
// else the embedded loopback one (written to a temporary file for the children).
//
//   tp_bench_transport --json > out/bench/transport.json
//   tp_bench_transport --codec-only --regions out/regions --json   (after tp_acquire --ply)
//   tp_bench_transport --sizes 1000,10000 --seconds 1 --no-ddsperf
#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/point_cloud/point_cloud_builder.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <regex>
#include <sstream>
#include <thread>

#include "acquisition/point_region.h"
#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/stats.h"
#include "core/subprocess.h"
#include "tp_transport.h"
#include "transport/dds_participant.h"
#include "transport/qos_profiles.h"
#include "transport/region_codec.h"
#include "transport/region_subscriber.h"
#include "transport/synthetic_regions.h"
#include "transport/wire.h"

using namespace tp;
using namespace tp::transport;

namespace {

using Clock = std::chrono::steady_clock;
double Now() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

// With --pin, the measuring side runs on CPU 0 and the echoing side on CPU 1, for ours and for
// ddsperf alike (`taskset`), so the scheduler cannot put a pair on one core in one run and on two
// in the next (the main source of run-to-run spread on a shared 2-core machine).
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

// A child process with stdout to a file and stderr to /dev/null; killed at destruction. A child
// that cannot be started is a failure of the run (exit 1), as it always was here.
Subprocess Spawn(const std::vector<std::string>& args, const std::string& stdout_path) {
  try {
    return Subprocess(args, SubprocessOptions{stdout_path, "/dev/null", false, true});
  } catch (const InputError& e) {
    throw std::runtime_error(e.what());
  }
}

std::string ReadFile(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// ---------------------------------------------------------------------------------------------
// Codec section

struct CodecRow {
  std::string name;
  double bytes_per_point = 0, encode_ns_per_point = 0, decode_ns_per_point = 0, max_error_m = 0;
  size_t bytes = 0;  // the encoded size
  // Encode / decode without the copies between our arrays and Draco's PointCloud, and the copies
  // alone (medians of each phase). Draco's encode copies the region into a PointCloud
  // (PointCloudBuilder), its decode copies the attributes back out point by point; our codecs read
  // and write the region's arrays directly, so for them "without" = the whole and the copy is 0.
  double encode_without_copy_ns_per_point = 0, encode_copy_ns_per_point = 0;
  double decode_without_copy_ns_per_point = 0, decode_copy_ns_per_point = 0;
};

// Medians over `reps` runs of f(&mid), which sets `mid` between its two phases: of the whole and of
// each phase (seconds).
struct SplitSeconds {
  double total = 0, first = 0, second = 0;
};
template <typename F>
SplitSeconds MedianSplitSeconds(int reps, F&& f) {
  std::vector<double> total, first, second;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = Clock::now();
    Clock::time_point mid = t0;
    f(&mid);
    const auto t1 = Clock::now();
    total.push_back(std::chrono::duration<double>(t1 - t0).count());
    first.push_back(std::chrono::duration<double>(mid - t0).count());
    second.push_back(std::chrono::duration<double>(t1 - mid).count());
  }
  return {Percentile(total, 0.5), Percentile(first, 0.5), Percentile(second, 0.5)};
}

template <typename F>
double MedianSeconds(int reps, F&& f) {
  std::vector<double> t;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = Clock::now();
    f();
    t.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
  }
  return Percentile(t, 0.5);
}

CodecRow BenchOurCodec(const acq::PointRegion& region, Codec codec, int reps) {
  CodecOptions o;
  o.codec = codec;
  EncodedHeader h;
  std::vector<uint8_t> payload;
  CodecScratch scratch, dscratch;
  acq::PointRegion out;
  const double n = std::max(1, region.num_points());
  CodecRow row;
  row.name = CodecName(codec);
  row.encode_ns_per_point =
      MedianSeconds(reps, [&] { EncodeRegion(region, o, &h, &payload, &scratch); }) / n * 1e9;
  row.decode_ns_per_point =
      MedianSeconds(reps,
                    [&] {
                      TP_CHECK(DecodeRegion(h, payload.data(), payload.size(), &out, &dscratch) ==
                               DecodeStatus::kOk);
                    }) /
      n * 1e9;
  row.bytes = payload.size();
  row.bytes_per_point = payload.size() / n;
  row.encode_without_copy_ns_per_point = row.encode_ns_per_point;
  row.decode_without_copy_ns_per_point = row.decode_ns_per_point;
  for (int i = 0; i < region.num_points(); ++i)
    row.max_error_m =
        std::max(row.max_error_m,
                 static_cast<double>((out.points[i] - region.points[i]).cwiseAbs().maxCoeff()));
  return row;
}

CodecRow BenchDraco(const acq::PointRegion& region, double resolution, int speed, int reps) {
  const int n = region.num_points();
  const double extent = (region.box_max - region.box_min).maxCoeff();
  // Draco's grid: extent / (2^bits - 1); pick the fewest bits with a step <= resolution.
  int bits = 1;
  while (bits < 30 && extent / ((1 << bits) - 1) > resolution) ++bits;
  std::unique_ptr<draco::PointCloud> pc;
  auto build = [&] {
    draco::PointCloudBuilder b;
    b.Start(n);
    const int pos = b.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
    const int col = b.AddAttribute(draco::GeometryAttribute::COLOR, 3, draco::DT_UINT8);
    b.SetAttributeValuesForAllPoints(pos, region.points.data(), sizeof(Eigen::Vector3f));
    b.SetAttributeValuesForAllPoints(col, region.colors.data(), sizeof(acq::Rgb8));
    pc = b.Finalize(false);
  };
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, bits);
  enc.SetSpeedOptions(speed, speed);
  draco::EncoderBuffer buffer;
  // Building the Draco cloud from our arrays is part of encoding; timed apart as well.
  const SplitSeconds enc_s = MedianSplitSeconds(reps, [&](Clock::time_point* mid) {
    build();
    *mid = Clock::now();
    buffer.Clear();
    const draco::Status st = enc.EncodePointCloudToBuffer(*pc, &buffer);
    TP_CHECK(st.ok());
  });
  std::vector<Eigen::Vector3f> points(n);
  std::vector<acq::Rgb8> colors(n);
  std::unique_ptr<draco::PointCloud> decoded;
  // Decoding, then copying the attributes out into our arrays (timed apart as well).
  const SplitSeconds dec_s = MedianSplitSeconds(reps, [&](Clock::time_point* mid) {
    draco::DecoderBuffer in;
    in.Init(buffer.data(), buffer.size());
    draco::Decoder dec;
    auto result = dec.DecodePointCloudFromBuffer(&in);
    TP_CHECK(result.ok());
    decoded = std::move(result).value();
    *mid = Clock::now();
    const draco::PointAttribute* pa =
        decoded->GetNamedAttribute(draco::GeometryAttribute::POSITION);
    const draco::PointAttribute* ca = decoded->GetNamedAttribute(draco::GeometryAttribute::COLOR);
    for (int i = 0; i < n; ++i) {
      pa->GetValue(pa->mapped_index(draco::PointIndex(i)), points[i].data());
      ca->GetValue(ca->mapped_index(draco::PointIndex(i)), colors[i].data());
    }
  });
  CodecRow row;
  row.name = "draco_speed" + std::to_string(speed) + "_q" + std::to_string(bits);
  const double per_point_ns = 1e9 / std::max(1, n);
  row.bytes = buffer.size();
  row.bytes_per_point = static_cast<double>(buffer.size()) / std::max(1, n);
  row.encode_ns_per_point = enc_s.total * per_point_ns;
  row.encode_copy_ns_per_point = enc_s.first * per_point_ns;
  row.encode_without_copy_ns_per_point = enc_s.second * per_point_ns;
  row.decode_ns_per_point = dec_s.total * per_point_ns;
  row.decode_without_copy_ns_per_point = dec_s.first * per_point_ns;
  row.decode_copy_ns_per_point = dec_s.second * per_point_ns;
  // Draco reorders points: error as the largest per-axis gap between sorted coordinates.
  double err = 0;
  for (int a = 0; a < 3; ++a) {
    std::vector<float> x(n), y(n);
    for (int i = 0; i < n; ++i) {
      x[i] = region.points[i][a];
      y[i] = points[i][a];
    }
    std::sort(x.begin(), x.end());
    std::sort(y.begin(), y.end());
    for (int i = 0; i < n; ++i) err = std::max(err, static_cast<double>(std::abs(x[i] - y[i])));
  }
  row.max_error_m = err;
  return row;
}

Json RowJson(const CodecRow& r, int points) {
  Json row;
  row["codec"] = r.name;
  row["bytes"] = r.bytes;
  row["bytes_per_point"] = r.bytes_per_point;
  row["ratio_vs_raw_float"] = 15.0 / r.bytes_per_point;
  row["encode_ns_per_point"] = r.encode_ns_per_point;
  row["decode_ns_per_point"] = r.decode_ns_per_point;
  row["encode_plus_decode_ms"] = (r.encode_ns_per_point + r.decode_ns_per_point) * points * 1e-6;
  row["encode_without_copy_ns_per_point"] = r.encode_without_copy_ns_per_point;
  row["encode_copy_ns_per_point"] = r.encode_copy_ns_per_point;
  row["decode_without_copy_ns_per_point"] = r.decode_without_copy_ns_per_point;
  row["decode_copy_ns_per_point"] = r.decode_copy_ns_per_point;
  row["encode_plus_decode_without_copy_ms"] =
      (r.encode_without_copy_ns_per_point + r.decode_without_copy_ns_per_point) * points * 1e-6;
  row["max_error_mm"] = r.max_error_m * 1e3;
  return row;
}

// ---------------------------------------------------------------------------------------------
// Recorded regions: what tp_acquire emits on a dataset, written by `tp_acquire --ply DIR`
// (PlyRegionSink: <source>_f<frame>_r<id>.ply, points in the order the node emitted them).

struct RecordedRegion {
  std::string name;  // the file name without .ply
  acq::PointRegion region;
};

// Every <source>_f<frame>_r<id>.ply of `dir` (backgrounds and other files skipped), sorted by name.
// Throws InputError naming the folder when it is not one or holds no region file, and naming the
// file when it cannot be read.
std::vector<RecordedRegion> LoadRecordedRegions(const std::string& dir) {
  namespace fs = std::filesystem;
  TP_THROW_UNLESS(fs::is_directory(dir), "--regions " << dir << ": not a folder");
  static const std::regex kRegionFile(R"((.+)_f(\d+)_r(\d+)\.ply)");
  std::vector<std::string> names;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (e.is_regular_file() && std::regex_match(name, kRegionFile)) names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  TP_THROW_UNLESS(!names.empty(), "--regions " << dir
                                               << ": no region file (<source>_f<frame>_r<id>.ply, "
                                                  "as tp_acquire --ply writes them)");
  std::vector<RecordedRegion> out;
  for (const std::string& name : names) {
    std::smatch m;
    std::regex_match(name, m, kRegionFile);
    RecordedRegion r;
    r.name = name.substr(0, name.size() - 4);
    r.region.source = m[1];
    r.region.frame_index = std::stoll(m[2]);
    r.region.region_id = static_cast<uint32_t>(std::stoul(m[3]));
    acq::ReadPly(dir + "/" + name, &r.region.points, &r.region.colors);
    r.region.UpdateBox();
    out.push_back(std::move(r));
  }
  return out;
}

// Our codecs and Draco on every recorded region: per-region rows and, per codec, the aggregate
// (bytes over all points, the sum of the per-region median times).
Json BenchRecordedRegions(const std::vector<RecordedRegion>& regions, int reps) {
  struct Total {
    std::string name;
    double bytes = 0, encode_ns = 0, decode_ns = 0, encode_wo_ns = 0, decode_wo_ns = 0,
           max_error_m = 0;
  };
  std::vector<Total> totals;
  Json per_region = Json::array();
  int64_t points = 0;
  int empty = 0;
  std::vector<double> sizes;
  std::fprintf(stderr,
               "recorded regions (%zu files, 1 mm, one core, median of %d): region, points, then "
               "per codec B/pt and encode+decode ms\n",
               regions.size(), reps);
  for (const RecordedRegion& rr : regions) {
    const int n = rr.region.num_points();
    if (n == 0) {
      ++empty;
      continue;
    }
    points += n;
    sizes.push_back(n);
    std::vector<CodecRow> rows;
    for (Codec c : {Codec::kQuantZstd, Codec::kQuantLz4, Codec::kRaw})
      rows.push_back(BenchOurCodec(rr.region, c, reps));
    for (int speed : {5, 10}) rows.push_back(BenchDraco(rr.region, 1e-3, speed, reps));
    Json rows_json = Json::array();
    std::fprintf(stderr, "  %-16s %7d", rr.name.c_str(), n);
    for (size_t k = 0; k < rows.size(); ++k) {
      const CodecRow& r = rows[k];
      std::string name =
          r.name.rfind("draco", 0) == 0 ? r.name.substr(0, r.name.find("_q")) : r.name;
      if (totals.size() <= k) totals.push_back({name});
      Total& t = totals[k];
      t.bytes += static_cast<double>(r.bytes);
      t.encode_ns += r.encode_ns_per_point * n;
      t.decode_ns += r.decode_ns_per_point * n;
      t.encode_wo_ns += r.encode_without_copy_ns_per_point * n;
      t.decode_wo_ns += r.decode_without_copy_ns_per_point * n;
      t.max_error_m = std::max(t.max_error_m, r.max_error_m);
      std::fprintf(stderr, "  %s %5.2f %7.3f", name.c_str(), r.bytes_per_point,
                   (r.encode_ns_per_point + r.decode_ns_per_point) * n * 1e-6);
      rows_json.push_back(RowJson(r, n));
    }
    std::fprintf(stderr, "\n");
    per_region.push_back(Json{{"region", rr.name}, {"points", n}, {"rows", std::move(rows_json)}});
  }
  TP_THROW_UNLESS(points > 0, "--regions: every region file is empty");
  Json agg = Json::array();
  std::fprintf(stderr,
               "recorded regions, aggregate over %d regions, %lld points (median region %.0f, max "
               "%.0f): codec, B/pt, encode ms, decode ms, encode / decode ms without Draco's "
               "copies, max err mm\n",
               static_cast<int>(sizes.size()), static_cast<long long>(points),
               Percentile(sizes, 0.5), Percentile(sizes, 1.0));
  for (const Total& t : totals) {
    std::fprintf(stderr, "  %-14s %6.2f %8.2f %8.2f %8.2f %8.2f %6.3f\n", t.name.c_str(),
                 t.bytes / points, t.encode_ns * 1e-6, t.decode_ns * 1e-6, t.encode_wo_ns * 1e-6,
                 t.decode_wo_ns * 1e-6, t.max_error_m * 1e3);
    Json a;
    a["codec"] = t.name;
    a["bytes"] = t.bytes;
    a["bytes_per_point"] = t.bytes / points;
    a["ratio_vs_raw_float"] = 15.0 * points / t.bytes;
    a["encode_ms"] = t.encode_ns * 1e-6;
    a["decode_ms"] = t.decode_ns * 1e-6;
    a["encode_plus_decode_ms"] = (t.encode_ns + t.decode_ns) * 1e-6;
    a["encode_without_copy_ms"] = t.encode_wo_ns * 1e-6;
    a["decode_without_copy_ms"] = t.decode_wo_ns * 1e-6;
    a["encode_plus_decode_without_copy_ms"] = (t.encode_wo_ns + t.decode_wo_ns) * 1e-6;
    a["max_error_mm"] = t.max_error_m * 1e3;
    agg.push_back(std::move(a));
  }
  Json js;
  js["files"] = regions.size();
  js["regions"] = sizes.size();
  js["empty_regions"] = empty;
  js["points"] = points;
  js["region_points_median"] = Percentile(sizes, 0.5);
  js["region_points_min"] = Percentile(sizes, 0.0);
  js["region_points_max"] = Percentile(sizes, 1.0);
  js["aggregate"] = std::move(agg);
  js["per_region"] = std::move(per_region);
  return js;
}

// ---------------------------------------------------------------------------------------------
// DDS ping-pong, sink and publisher roles

struct BenchTopics {
  explicit BenchTopics(DdsParticipant& p) {
    ping = DdsCheck(
        dds_create_topic(p.participant(), &tp_dds_Region_desc, "tp_bench_ping", nullptr, nullptr),
        "ping topic");
    pong = DdsCheck(
        dds_create_topic(p.participant(), &tp_dds_Region_desc, "tp_bench_pong", nullptr, nullptr),
        "pong topic");
    flood = DdsCheck(
        dds_create_topic(p.participant(), &tp_dds_Region_desc, "tp_bench_flood", nullptr, nullptr),
        "flood topic");
  }
  dds_entity_t ping = 0, pong = 0, flood = 0;
};

// Ping-pong: the region profile. Flood (throughput): reliable keep-all, like ddsperf pub/sub's
// default, so both count what a flow-controlled stream carries rather than what best-effort drops.
void FloodQos(dds_qos_t* q) {
  ApplyProfile(TopicKind::kRegions, q);
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, ToDuration(1.0));
  dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
}

dds_entity_t MakeWriter(DdsParticipant& p, dds_entity_t topic, bool flood = false) {
  Qos q;
  ApplyProfile(TopicKind::kRegions, q.get());
  if (flood) FloodQos(q.get());
  return DdsCheck(dds_create_writer(p.publisher(), topic, q.get(), nullptr),
                  "dds_create_writer(bench)");
}
dds_entity_t MakeReader(DdsParticipant& p, dds_entity_t topic, bool flood = false) {
  Qos q;
  ApplyProfile(TopicKind::kRegions, q.get());
  if (flood) FloodQos(q.get());
  return DdsCheck(dds_create_reader(p.subscriber(), topic, q.get(), nullptr),
                  "dds_create_reader(bench)");
}

bool WaitMatched(dds_entity_t writer, dds_entity_t reader, double timeout_s) {
  const double end = Now() + timeout_s;
  while (Now() < end) {
    dds_publication_matched_status_t pm;
    dds_subscription_matched_status_t sm;
    DdsCheck(dds_get_publication_matched_status(writer, &pm), "publication matched");
    DdsCheck(dds_get_subscription_matched_status(reader, &sm), "subscription matched");
    if (pm.current_count > 0 && sm.current_count > 0) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

// Echoes every ping back (loaned samples, no copy) until `seconds` pass.
int RunPong(DdsParticipant& p, double seconds) {
  BenchTopics t(p);
  const dds_entity_t reader = MakeReader(p, t.ping), writer = MakeWriter(p, t.pong);
  const dds_entity_t ws = DdsCheck(dds_create_waitset(p.participant()), "waitset");
  const dds_entity_t rc =
      DdsCheck(dds_create_readcondition(reader, DDS_ANY_STATE), "readcondition");
  DdsCheck(dds_waitset_attach(ws, rc, 0), "attach");
  const double end = Now() + seconds;
  void* samples[1] = {nullptr};
  dds_sample_info_t infos[1];
  while (Now() < end) {
    DdsCheck(dds_waitset_wait(ws, nullptr, 0, ToDuration(0.1)), "wait");
    for (;;) {
      const int n = DdsCheck(dds_take(reader, samples, infos, 1, 1), "take(ping)");
      if (n <= 0) break;
      if (infos[0].valid_data) DdsCheck(dds_write(writer, samples[0]), "write(pong)");
      DdsCheck(dds_return_loan(reader, samples, n), "return_loan");
    }
  }
  return kExitOk;
}

// Counts what arrives on the flood topic for `seconds` after the first sample; writes JSON.
int RunSink(DdsParticipant& p, double seconds, const std::string& out_path) {
  BenchTopics t(p);
  const dds_entity_t reader = MakeReader(p, t.flood, true);
  const dds_entity_t ws = DdsCheck(dds_create_waitset(p.participant()), "waitset");
  const dds_entity_t rc =
      DdsCheck(dds_create_readcondition(reader, DDS_ANY_STATE), "readcondition");
  DdsCheck(dds_waitset_attach(ws, rc, 0), "attach");
  constexpr int kTake = 256;
  std::vector<void*> samples(kTake, nullptr);
  std::vector<dds_sample_info_t> infos(kTake);
  // Counted from 0.5 s after the first sample (flow control ramps up) for `seconds`.
  constexpr double kSkipS = 0.5;
  int64_t count = 0, bytes = 0;
  double first = -1, last = -1, t_begin = -1;
  const double give_up = Now() + seconds + 10;
  while (Now() < give_up && (first < 0 || Now() < first + kSkipS + seconds)) {
    DdsCheck(dds_waitset_wait(ws, nullptr, 0, ToDuration(0.05)), "wait");
    for (;;) {
      const int n =
          DdsCheck(dds_take(reader, samples.data(), infos.data(), kTake, kTake), "take(flood)");
      if (n <= 0) break;
      const double now = Now();
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        if (first < 0) first = now;
        if (now < first + kSkipS) continue;
        if (t_begin < 0) t_begin = now;
        last = now;
        ++count;
        bytes += static_cast<const tp_dds_Region*>(samples[i])->payload._length;
      }
      DdsCheck(dds_return_loan(reader, samples.data(), n), "return_loan");
    }
  }
  std::ofstream f(out_path);
  f << count << " " << bytes << " " << (t_begin >= 0 && last > t_begin ? last - t_begin : 0)
    << "\n";
  return kExitOk;
}

struct LatencyResult {
  double p50_us = NAN, p99_us = NAN;
  int64_t roundtrips = 0, timeouts = 0;
};

LatencyResult PingPong(DdsParticipant& p, const BenchTopics& t, tp_dds_Region* sample,
                       double seconds, int domain, const std::string& partition) {
  const dds_entity_t writer = MakeWriter(p, t.ping), reader = MakeReader(p, t.pong);
  Subprocess pong =
      Spawn(Pinned(1, {SelfPath(), "--role", "pong", "--domain", std::to_string(domain),
                       "--partition", partition, "--seconds", std::to_string(seconds + 4)}),
            "/dev/null");
  LatencyResult res;
  if (!WaitMatched(writer, reader, 10))
    throw std::runtime_error("ping-pong: the pong process did not match within 10 s");
  const dds_entity_t ws = DdsCheck(dds_create_waitset(p.participant()), "waitset");
  const dds_entity_t rc =
      DdsCheck(dds_create_readcondition(reader, DDS_ANY_STATE), "readcondition");
  DdsCheck(dds_waitset_attach(ws, rc, 0), "attach");
  void* samples[1] = {nullptr};
  dds_sample_info_t infos[1];
  std::vector<double> half_rtt;
  const double start = Now(), warm = start + 0.3, end = warm + seconds;
  int64_t seq = 0;
  while (Now() < end) {
    sample->frame_index = ++seq;
    const auto t0 = Clock::now();
    DdsCheck(dds_write(writer, sample), "write(ping)");
    bool got = false;
    while (!got) {
      const dds_return_t w =
          DdsCheck(dds_waitset_wait(ws, nullptr, 0, ToDuration(1.0)), "wait(pong)");
      if (w == 0) break;  // lost (best-effort): send the next one
      const int n = DdsCheck(dds_take(reader, samples, infos, 1, 1), "take(pong)");
      if (n > 0) {
        got = infos[0].valid_data &&
              static_cast<const tp_dds_Region*>(samples[0])->frame_index == seq;
        DdsCheck(dds_return_loan(reader, samples, n), "return_loan");
      }
    }
    const double rtt = std::chrono::duration<double>(Clock::now() - t0).count();
    if (!got) {
      ++res.timeouts;
      continue;
    }
    if (Now() >= warm) half_rtt.push_back(rtt / 2);
  }
  dds_delete(ws);
  dds_delete(writer);
  dds_delete(reader);
  res.roundtrips = static_cast<int64_t>(half_rtt.size());
  res.p50_us = Percentile(half_rtt, 0.5) * 1e6;
  res.p99_us = Percentile(half_rtt, 0.99) * 1e6;
  return res;
}

struct ThroughputResult {
  double samples_per_s = NAN, mbytes_per_s = NAN, sent_per_s = NAN;
};

ThroughputResult Flood(DdsParticipant& p, const BenchTopics& t, tp_dds_Region* sample,
                       double seconds, int domain, const std::string& partition) {
  const std::string out = "/tmp/tp_bench_sink_" + std::to_string(getpid()) + ".txt";
  Subprocess sink = Spawn(
      Pinned(1, {SelfPath(), "--role", "sink", "--domain", std::to_string(domain), "--partition",
                 partition, "--seconds", std::to_string(seconds), "--out-file", out}),
      "/dev/null");
  const dds_entity_t writer = MakeWriter(p, t.flood, true);
  const double end_match = Now() + 10;
  for (;;) {
    dds_publication_matched_status_t pm;
    DdsCheck(dds_get_publication_matched_status(writer, &pm), "publication matched");
    if (pm.current_count > 0) break;
    if (Now() > end_match)
      throw std::runtime_error("throughput: the sink process did not match within 10 s");
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the sink's side of discovery
  int64_t sent = 0;
  const double start = Now(), end = start + seconds + 0.8;
  const uint32_t id = sample->region_id;
  while (Now() < end) {
    sample->frame_index = ++sent;
    sample->region_id = static_cast<uint32_t>(sent % 64);  // 64 live regions
    const dds_return_t rc = dds_write(writer, sample);
    if (rc == DDS_RETCODE_TIMEOUT) continue;  // flow control held us back for the blocking time
    DdsCheck(rc, "write(flood)");
  }
  sample->region_id = id;
  const double sent_s = Now() - start;
  sink.Wait();
  dds_delete(writer);
  ThroughputResult r;
  std::istringstream in(ReadFile(out));
  std::remove(out.c_str());
  int64_t count = 0, bytes = 0;
  double dur = 0;
  if (in >> count >> bytes >> dur && dur > 0) {
    r.samples_per_s = count / dur;
    r.mbytes_per_s = bytes / dur / 1e6;
  }
  r.sent_per_s = sent / sent_s;
  return r;
}

// ddsperf ping/pong on `size` bytes (KS topic: size includes its 12-byte fixed part): median over
// the per-second reports (the first skipped) of their 50% and 99% values.
LatencyResult DdsperfLatency(int domain, size_t size, double seconds, const std::string& mode) {
  const std::string tag = std::to_string(getpid());
  const std::string ping_out = "/tmp/tp_bench_ddsperf_ping_" + tag + ".txt";
  const int dur = static_cast<int>(std::ceil(seconds)) + 2;
  LatencyResult res;
  {
    Subprocess pong = Spawn(Pinned(1, {"ddsperf", "-i", std::to_string(domain), "-D",
                                       std::to_string(dur + 2), "-u", "pong", mode}),
                            "/dev/null");
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    Subprocess ping =
        Spawn(Pinned(0, {"ddsperf", "-i", std::to_string(domain), "-D", std::to_string(dur), "-u",
                         "ping", "size", std::to_string(size), mode}),
              ping_out);
    ping.Wait();
  }
  const std::string text = ReadFile(ping_out);
  std::remove(ping_out.c_str());
  const std::regex line(
      R"(size (\d+) mean [0-9.]+us min [0-9.]+us 50% ([0-9.]+)us 90% [0-9.]+us 99% ([0-9.]+)us max [0-9.]+us cnt (\d+))");
  std::vector<double> p50, p99;
  int64_t cnt = 0;
  bool first = true;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), line); it != std::sregex_iterator();
       ++it) {
    if (first) {  // discovery and warm-up
      first = false;
      continue;
    }
    p50.push_back(std::stod((*it)[2]));
    p99.push_back(std::stod((*it)[3]));
    cnt += std::stoll((*it)[4]);
  }
  res.p50_us = Percentile(p50, 0.5);
  res.p99_us = Percentile(p99, 0.5);
  res.roundtrips = cnt;
  return res;
}

// ddsperf pub/sub on `size` bytes, reliable (its default): median of the subscriber's per-second
// rates.
ThroughputResult DdsperfThroughput(int domain, size_t size, double seconds) {
  const std::string sub_out = "/tmp/tp_bench_ddsperf_sub_" + std::to_string(getpid()) + ".txt";
  const int dur = static_cast<int>(std::ceil(seconds)) + 2;
  {
    Subprocess sub = Spawn(Pinned(1, {"ddsperf", "-i", std::to_string(domain), "-D",
                                      std::to_string(dur + 1), "sub", "waitset"}),
                           sub_out);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    Subprocess pub = Spawn(Pinned(0, {"ddsperf", "-i", std::to_string(domain), "-D",
                                      std::to_string(dur), "pub", "size", std::to_string(size)}),
                           "/dev/null");
    pub.Wait();
    sub.Wait();
  }
  const std::string text = ReadFile(sub_out);
  std::remove(sub_out.c_str());
  const std::regex line(
      R"(size (\d+) total \d+ lost \d+ delta (\d+) lost \d+ rate ([0-9.]+) kS/s ([0-9.]+) Mb/s)");
  std::vector<double> rate, mbps;
  bool first = true;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), line); it != std::sregex_iterator();
       ++it) {
    if (first) {
      first = false;
      continue;
    }
    rate.push_back(std::stod((*it)[3]) * 1e3);
    mbps.push_back(std::stod((*it)[4]));
  }
  ThroughputResult r;
  r.samples_per_s = Percentile(rate, 0.5);
  r.mbytes_per_s = Percentile(mbps, 0.5) / 8.0;  // Mb/s -> MB/s
  return r;
}

// Serialised size of a region sample (CDR: what ddsperf's size should match).
size_t SerializedSize(const tp_dds_Region& s) {
  auto str = [](const char* c) { return 4 + std::strlen(c) + 1; };
  size_t n = 4;  // encapsulation header
  n += str(s.source);
  n = (n + 3) & ~size_t{3};
  n += 4;  // region_id
  n = (n + 7) & ~size_t{7};
  n += 8 + 8 + 8;  // frame_index, timestamp, capture_wall_ns
  n += str(s.frame_id);
  n = (n + 3) & ~size_t{3};
  n += 24 + 4 + 1;  // boxes, num_points, codec
  n = (n + 3) & ~size_t{3};
  n += 4 + 4 + 4 + s.payload._length;  // resolution, raw_size, sequence
  return n;
}

// Late joiner and dead node, against tp_publish_synthetic children.
std::vector<double> LateJoin(const DdsOptions& base, int runs) {
  std::vector<double> t;
  const std::string publisher =
      SelfPath().substr(0, SelfPath().rfind('/')) + "/tp_publish_synthetic";
  for (int r = 0; r < runs; ++r) {
    DdsOptions o = base;
    o.partition = base.partition + "_late" + std::to_string(r);
    Subprocess pub =
        Spawn({publisher, "--domain", std::to_string(o.domain_id), "--partition", o.partition,
               "--source", "t0", "--background-points", "250000", "--regions", "0", "--quiet"},
              "/dev/null");
    std::this_thread::sleep_for(
        std::chrono::milliseconds(1500));  // the publisher is up and has published
    const double t0 = Now();
    DdsParticipant p(o);
    ReceivedScene scene;
    RegionSubscriber sub(p, {}, scene.Callbacks());
    while (!(scene.rig && scene.backgrounds.count("t0")) && Now() < t0 + 10) sub.Poll(0.01);
    t.push_back(scene.rig && scene.backgrounds.count("t0") ? Now() - t0 : NAN);
  }
  return t;
}

std::vector<double> DeadNode(const DdsOptions& base, int runs) {
  std::vector<double> t;
  const std::string publisher =
      SelfPath().substr(0, SelfPath().rfind('/')) + "/tp_publish_synthetic";
  for (int r = 0; r < runs; ++r) {
    DdsOptions o = base;
    o.partition = base.partition + "_dead" + std::to_string(r);
    DdsParticipant p(o);
    double dead_at = -1;
    SubscriberCallbacks cb;
    cb.on_liveliness = [&](const std::string&, bool alive) {
      if (!alive && dead_at < 0) dead_at = Now();
    };
    RegionSubscriber sub(p, {}, cb);
    Subprocess pub = Spawn({publisher, "--domain", std::to_string(o.domain_id), "--partition",
                            o.partition, "--source", "t0", "--points", "2000", "--quiet"},
                           "/dev/null");
    const double until = Now() + 10;
    while (sub.alive().count("t0") == 0 && Now() < until) sub.Poll(0.01);
    for (int k = 0; k < 20; ++k) sub.Poll(0.01);  // running for a moment
    const double killed = Now();
    pub.Kill();
    while (dead_at < 0 && Now() < killed + 10) sub.Poll(0.01);
    t.push_back(dead_at > 0 ? dead_at - killed : NAN);
  }
  return t;
}

std::vector<int> ParseSizes(const std::string& s) {
  std::vector<int> v;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    TP_THROW_UNLESS(!item.empty() && item.find_first_not_of("0123456789") == std::string::npos,
                    "--sizes: '" << item << "' is not a point count");
    v.push_back(std::stoi(item));
  }
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  ArgParser args("tp_bench_transport",
                 "Transport benchmark: codec vs raw vs Draco, DDS latency/throughput vs ddsperf.");
  std::string sizes_text = "1000,10000,60000,250000", role, partition, out_file, regions_dir;
  int reps = 7, domain = 37, rounds = 5;
  double seconds = 1.0, tput_seconds = 2.0;
  bool json = false, no_ddsperf = false, no_dds = false, no_pin = false;
  args.AddString("--sizes", &sizes_text, "N,N,...", "region sizes in points");
  args.AddInt("--reps", &reps, "N", "codec repetitions (median)");
  args.AddString("--regions", &regions_dir, "DIR",
                 "also benchmark the codecs on recorded regions (tp_acquire --ply DIR output)");
  args.AddDouble("--seconds", &seconds, "S", "seconds per latency round / throughput run");
  args.AddDouble("--throughput-seconds", &tput_seconds, "S",
                 "seconds per throughput run (after a 0.5 s ramp)");
  args.AddInt("--rounds", &rounds, "N", "interleaved latency rounds (ours, ddsperf), medians");
  args.AddInt("--domain", &domain, "ID", "DDS domain for the benchmark (ours and ddsperf)");
  args.AddFlag("--json", &json, "print the summary as JSON on stdout");
  args.AddFlag("--no-ddsperf", &no_ddsperf, "skip the ddsperf peer");
  args.AddFlag("--codec-only", &no_dds, "codec section only");
  args.AddFlag("--no-pin", &no_pin, "do not pin the two sides to CPUs 0 and 1");
  args.AddString("--role", &role, "pong|sink", "(internal) child process role");
  args.AddString("--partition", &partition, "NAME", "(internal) partition");
  args.AddString("--out-file", &out_file, "FILE", "(internal) sink result file");
  if (int code = args.Parse(argc, argv); code >= 0) return code;

  return RunWithExitCodes("tp_bench_transport", [&]() -> int {
    if (!role.empty()) {
      DdsOptions o;
      o.domain_id = domain;
      o.partition = partition;
      DdsParticipant p(o);
      if (role == "pong") return RunPong(p, seconds);
      if (role == "sink") return RunSink(p, seconds, out_file);
      TP_THROW("--role '" << role << "': not pong or sink");
    }
    const std::vector<int> sizes = ParseSizes(sizes_text);
    // Read (and checked) before anything is measured.
    const std::vector<RecordedRegion> recorded =
        regions_dir.empty() ? std::vector<RecordedRegion>{} : LoadRecordedRegions(regions_dir);
    g_pin = !no_pin && std::thread::hardware_concurrency() >= 2 &&
            std::system("taskset -c 0 true >/dev/null 2>&1") == 0;
    if (g_pin) {  // this process (and the DDS threads it creates) on CPU 0
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(0, &set);
      TP_CHECK(sched_setaffinity(0, sizeof(set), &set) == 0);
    }
    // One configuration for every process of the run.
    std::string config_path;
    if (const char* env = std::getenv("CYCLONEDDS_URI"); env == nullptr || env[0] == '\0') {
      config_path = "/tmp/tp_bench_transport_" + std::to_string(getpid()) + ".xml";
      std::ofstream(config_path) << EmbeddedLoopbackConfig();
      setenv("CYCLONEDDS_URI", ("file://" + config_path).c_str(), 1);
    }
    Json js;
    js["machine_cores"] = std::thread::hardware_concurrency();
    js["pinned"] = g_pin;
    js["rounds"] = rounds;
    js["seconds"] = seconds;
    js["throughput_seconds"] = tput_seconds;
    js["config"] = std::getenv("CYCLONEDDS_URI");
    Json codec_json = Json::array();
    std::fprintf(stderr,
                 "codec (1 mm, one core, median of %d): size, codec, B/pt, ratio vs raw, encode "
                 "ns/pt, decode ns/pt, max err mm, encode / decode ns/pt without the copies into "
                 "and out of Draco's PointCloud\n",
                 reps);
    std::map<int, std::vector<uint8_t>> payloads;
    std::map<int, EncodedHeader> headers;
    std::map<int, acq::PointRegion> regions;
    for (size_t si = 0; si < sizes.size(); ++si) {
      SyntheticRegionOptions so;
      so.num_points = sizes[si];
      regions[sizes[si]] = MakeSyntheticRegion("t0", 1, 7, so);
      const acq::PointRegion& region = regions[sizes[si]];
      std::vector<CodecRow> rows;
      for (Codec c : {Codec::kQuantZstd, Codec::kQuantLz4, Codec::kQuantNone, Codec::kRaw})
        rows.push_back(BenchOurCodec(region, c, reps));
      for (int speed : {5, 10})
        rows.push_back(BenchDraco(region, 1e-3, speed, std::max(1, reps / 2)));
      Json rows_json = Json::array();
      for (size_t k = 0; k < rows.size(); ++k) {
        const CodecRow& r = rows[k];
        std::fprintf(stderr, "  %7d %-18s %6.2f %6.2fx %8.2f %8.2f %6.3f  %8.2f %8.2f\n", sizes[si],
                     r.name.c_str(), r.bytes_per_point, 15.0 / r.bytes_per_point,
                     r.encode_ns_per_point, r.decode_ns_per_point, r.max_error_m * 1e3,
                     r.encode_without_copy_ns_per_point, r.decode_without_copy_ns_per_point);
        rows_json.push_back(RowJson(r, sizes[si]));
      }
      codec_json.push_back(Json{{"points", sizes[si]}, {"rows", std::move(rows_json)}});
      CodecScratch scratch;
      EncodeRegion(region, CodecOptions{}, &headers[sizes[si]], &payloads[sizes[si]], &scratch);
    }
    js["codec"] = std::move(codec_json);
    if (!regions_dir.empty()) {
      Json rec = BenchRecordedRegions(recorded, reps);
      rec["dir"] = regions_dir;
      js["codec_recorded"] = std::move(rec);
    }

    if (!no_dds) {
      DdsOptions o;
      o.domain_id = domain;
      o.partition = "tp_bench_" + std::to_string(getpid());
      DdsParticipant p(o);
      BenchTopics topics(p);
      Json dds_json = Json::array();
      std::fprintf(stderr,
                   "dds (loopback; latency best-effort, throughput reliable): size, payload B, "
                   "ours p50/p99 us, ddsperf p50/p99 us, ratio p50; "
                   "throughput ours vs ddsperf samples/s (MB/s)\n");
      for (size_t si = 0; si < sizes.size(); ++si) {
        const int n = sizes[si];
        tp_dds_Region sample{};
        FillRegionSample(regions[n], headers[n], payloads[n], &sample);
        const size_t ser = SerializedSize(sample);
        // Latency in interleaved rounds (ours, ddsperf waitset, ddsperf listener, ...), medians of
        // the rounds' values: the machine is shared, and load drifts within a run.
        std::vector<LatencyResult> r_ours, r_peer, r_listener;
        for (int round = 0; round < rounds; ++round) {
          r_ours.push_back(PingPong(p, topics, &sample, seconds, domain, o.partition));
          if (!no_ddsperf) {
            r_peer.push_back(
                DdsperfLatency(domain, ser, seconds, "waitset"));  // the same triggering as ours
            r_listener.push_back(DdsperfLatency(domain, ser, seconds, "listener"));
          }
        }
        auto med = [](const std::vector<LatencyResult>& v) {
          LatencyResult m;
          std::vector<double> a, b;
          for (const LatencyResult& r : v) {
            a.push_back(r.p50_us);
            b.push_back(r.p99_us);
            m.roundtrips += r.roundtrips;
            m.timeouts += r.timeouts;
          }
          m.p50_us = Percentile(a, 0.5);
          m.p99_us = Percentile(b, 0.5);
          return m;
        };
        const LatencyResult ours = med(r_ours), peer = med(r_peer), peer_listener = med(r_listener);
        const ThroughputResult ours_tp =
            Flood(p, topics, &sample, tput_seconds, domain, o.partition);
        ThroughputResult peer_tp;
        if (!no_ddsperf) peer_tp = DdsperfThroughput(domain, ser, tput_seconds);
        std::fprintf(stderr,
                     "  %7d %8zu  %8.1f / %8.1f   %8.1f / %8.1f (listener %.1f / %.1f)  %5.2fx;  "
                     "%8.0f (%7.1f) vs %8.0f (%7.1f)  [%lld ours, %lld timeouts]\n",
                     n, ser, ours.p50_us, ours.p99_us, peer.p50_us, peer.p99_us,
                     peer_listener.p50_us, peer_listener.p99_us, ours.p50_us / peer.p50_us,
                     ours_tp.samples_per_s, ours_tp.mbytes_per_s, peer_tp.samples_per_s,
                     peer_tp.mbytes_per_s, static_cast<long long>(ours.roundtrips),
                     static_cast<long long>(ours.timeouts));
        Json d;
        d["points"] = n;
        d["serialized_bytes"] = ser;
        Json& lat = d["latency_us"];
        lat["ours_p50"] = ours.p50_us;
        lat["ours_p99"] = ours.p99_us;
        lat["ours_roundtrips"] = ours.roundtrips;
        lat["ours_timeouts"] = ours.timeouts;
        lat["ddsperf_p50"] = peer.p50_us;
        lat["ddsperf_p99"] = peer.p99_us;
        lat["ddsperf_listener_p50"] = peer_listener.p50_us;
        lat["ddsperf_listener_p99"] = peer_listener.p99_us;
        lat["ratio_p50"] = ours.p50_us / peer.p50_us;
        lat["ratio_p99"] = ours.p99_us / peer.p99_us;
        Json tput;
        tput["ours_samples_per_s"] = ours_tp.samples_per_s;
        tput["ours_MB_per_s"] = ours_tp.mbytes_per_s;
        tput["ours_sent_per_s"] = ours_tp.sent_per_s;
        tput["ddsperf_samples_per_s"] = peer_tp.samples_per_s;
        tput["ddsperf_MB_per_s"] = peer_tp.mbytes_per_s;
        tput["ratio"] = ours_tp.samples_per_s / peer_tp.samples_per_s;
        d["throughput"] = std::move(tput);
        dds_json.push_back(std::move(d));
      }
      js["dds"] = std::move(dds_json);
      const std::vector<double> late = LateJoin(o, 3), dead = DeadNode(o, 3);
      std::fprintf(stderr, "late joiner holds rig + 250k-point background after (s):");
      for (double v : late) std::fprintf(stderr, " %.3f", v);
      std::fprintf(stderr, "\ndead node noticed after SIGKILL (s):");
      for (double v : dead) std::fprintf(stderr, " %.3f", v);
      std::fprintf(stderr, "\n");
      js["late_join_s"] = late;
      js["dead_node_s"] = dead;
    }
    if (json) std::printf("%s\n", DumpJson(js, -1).c_str());
    if (!config_path.empty()) std::remove(config_path.c_str());
    return kExitOk;
  });
}
