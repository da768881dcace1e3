// tp_record: records everything we publish on a DDS domain (our topics and the ROS 2 ones) into
// one MCAP file (transport/mcap/dds_recorder.h), repairs a recording that was killed, and lists a
// file's contents.
//
//   tp_record --out out/session.mcap &  ...;  kill -INT $!     # SIGINT/SIGTERM: close cleanly
//   tp_record --domain 61 --partition lab --duration 30 --topics '/tf,/tf_static,tp_*' --out s.mcap
//   tp_record --repair killed.mcap fixed.mcap      # every complete chunk's messages
//   tp_record --info s.mcap                        # JSON: size, topics, message counts
//
// Progress: one line per second on stderr (messages, MB, MB/s, per topic). At the end a JSON
// summary (--json on stdout, --stats-json FILE): per topic messages, bytes and DDS losses, and the
// recorder's own CPU time (getrusage) per second and per 10 MB/s of stream.
//
// Exit codes: 0 ok; 1 failure (a write error, DDS); 2 usage; 3 bad input (--repair/--info of a
// file that is not MCAP, a bad option value).
#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/stats.h"
#include "transport/dds_participant.h"
#include "transport/mcap/dds_recorder.h"
#include "transport/mcap/mcap_reader.h"
#include "transport/mcap/mcap_writer.h"

using namespace tp;
using namespace tp::transport;
using namespace tp::transport::mcap;

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

double CpuSeconds() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

Json ChannelsJson(const std::map<uint16_t, McapChannel>& channels,
                  const std::map<uint16_t, McapSchema>& schemas,
                  const std::map<uint16_t, uint64_t>& counts) {
  Json topics = Json::object();
  for (const auto& [id, ch] : channels) {
    const auto s = schemas.find(ch.schema_id);
    const auto n = counts.find(id);
    topics[ch.topic] = {{"channel", id},
                        {"schema", s == schemas.end() ? "" : s->second.name},
                        {"schema_encoding", s == schemas.end() ? "" : s->second.encoding},
                        {"message_encoding", ch.message_encoding},
                        {"messages", n == counts.end() ? 0 : n->second}};
  }
  return topics;
}

Json ScanJson(const McapScanResult& r) {
  Json j;
  j["file_bytes"] = r.file_size;
  j["messages"] = r.messages;
  j["chunks"] = r.chunks;
  j["message_start_time_ns"] = r.message_start_time;
  j["message_end_time_ns"] = r.message_end_time;
  j["complete"] = !r.damaged();
  if (r.damaged()) {
    j["damage_offset"] = r.damage_offset;
    j["damage"] = r.damage;
  }
  j["topics"] = ChannelsJson(r.channels, r.schemas, r.channel_messages);
  return j;
}

int Info(const std::string& path) {
  McapSummary s;
  std::string why;
  Json j;
  j["file"] = path;
  if (ReadMcapSummary(path, &s, &why)) {
    j["file_bytes"] = std::filesystem::file_size(path);
    j["source"] = "summary";
    j["messages"] = s.messages;
    j["chunks"] = s.chunks;
    j["message_start_time_ns"] = s.message_start_time;
    j["message_end_time_ns"] = s.message_end_time;
    j["duration_s"] = 1e-9 * static_cast<double>(s.message_end_time - s.message_start_time);
    j["topics"] = ChannelsJson(s.channels, s.schemas, s.channel_messages);
  } else {
    std::fprintf(stderr, "tp_record: %s: no summary (%s); scanning the file\n", path.c_str(),
                 why.c_str());
    const McapScanResult r = ScanMcap(path);
    j.update(ScanJson(r));
    j["source"] = "scan";
    j["summary_missing"] = why;
  }
  std::printf("%s\n", DumpJson(j).c_str());
  return kExitOk;
}

int Repair(const std::string& in, const std::string& out, const McapWriterOptions& wo) {
  TP_THROW_UNLESS(std::filesystem::absolute(in) != std::filesystem::absolute(out),
                  "--repair " << in << " " << out << ": the output must be another file");
  const McapRepairReport rep = RepairMcap(in, out, wo);
  const McapScanResult& r = rep.scan;
  if (r.damaged())
    std::fprintf(stderr,
                 "tp_record: %s (%llu bytes): damage at %s\n"
                 "tp_record: recovered %llu messages in %llu complete chunks (%llu bytes from the "
                 "damage on dropped) into %s\n",
                 in.c_str(), static_cast<unsigned long long>(r.file_size), r.damage.c_str(),
                 static_cast<unsigned long long>(r.messages),
                 static_cast<unsigned long long>(r.chunks),
                 static_cast<unsigned long long>(r.file_size - r.damage_offset), out.c_str());
  else
    std::fprintf(stderr, "tp_record: %s: no damage; %llu messages in %llu chunks rewritten to %s\n",
                 in.c_str(), static_cast<unsigned long long>(r.messages),
                 static_cast<unsigned long long>(r.chunks), out.c_str());
  Json j = ScanJson(r);
  j["input"] = in;
  j["output"] = out;
  j["output_bytes"] = rep.written_bytes;
  std::printf("%s\n", DumpJson(j).c_str());
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  ArgParser args("tp_record",
                 "Records our DDS topics and the ROS 2 ones (rt/...) into one MCAP file; repairs "
                 "and lists MCAP files.");
  DdsOptions dds;
  RecorderOptions ro;
  McapWriterOptions wo;
  std::string out = "session.mcap", topics, compression = "zstd", stats_json;
  double duration = 0, flush_s = 1.0;
  int chunk_kib = 1024;
  bool json = false, quiet = false, repair = false, info = false;
  std::vector<std::string> positional;
  args.AddInt("--domain", &dds.domain_id, "ID", "DDS domain id");
  args.AddString("--partition", &dds.partition, "NAME", "DDS partition of our topics");
  args.AddString("--ros2-partition", &ro.ros2_partition, "NAME",
                 "partition of the ROS 2 topics (default none, as ROS 2)");
  args.AddString("--config", &dds.config, "XML|URI", "Cyclone DDS configuration");
  args.AddString("--out", &out, "FILE", "MCAP file to write");
  args.AddDouble("--duration", &duration, "S", "seconds to record (0: until SIGINT/SIGTERM)");
  args.AddString("--topics", &topics, "LIST",
                 "comma-separated topics to record, as named in the file (/tf, tp_regions); "
                 "'prefix*' matches a prefix; default all");
  args.AddString("--compression", &compression, "NAME", "chunk compression: zstd or none");
  args.AddInt("--chunk-kib", &chunk_kib, "KIB", "close a chunk at this many KiB uncompressed");
  args.AddDouble("--min-saving", &wo.min_saving, "F",
                 "store a chunk uncompressed when zstd saves less than this fraction (0..1)");
  args.AddDouble("--flush", &flush_s, "S",
                 "close the open chunk at least this often (what a SIGKILL can lose)");
  args.AddString("--stats-json", &stats_json, "FILE", "write the end-of-run summary JSON here");
  args.AddFlag("--json", &json, "print the end-of-run summary JSON on stdout");
  args.AddFlag("--quiet", &quiet, "no progress on stderr");
  args.AddFlag("--repair", &repair,
               "tp_record --repair IN OUT: rewrite a damaged or unclosed recording into a valid "
               "one with every complete chunk's messages");
  args.AddFlag("--info", &info, "tp_record --info FILE: print the file's topics and counts");
  args.AddPositional(&positional, "FILE", "--repair IN OUT, or --info FILE");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  auto usage = [&](const std::string& what) {
    std::fprintf(stderr, "tp_record: %s\n%s", what.c_str(), args.Usage().c_str());
    return kExitUsage;
  };
  if (repair && info) return usage("--repair and --info exclude each other");
  if (repair && positional.size() != 2) return usage("--repair needs IN OUT");
  if (info && positional.size() != 1) return usage("--info needs FILE");
  if (!repair && !info && !positional.empty())
    return usage("unexpected argument '" + positional[0] + "'");
  if (duration < 0) return usage("--duration must be >= 0");
  if (flush_s <= 0) return usage("--flush must be > 0");
  if (compression != "zstd" && compression != "none")
    return usage("--compression '" + compression + "': zstd or none");
  if (chunk_kib < 1 || chunk_kib > 1024 * 1024) return usage("--chunk-kib must lie in 1..1048576");
  if (wo.min_saving < 0 || wo.min_saving >= 1) return usage("--min-saving must lie in [0, 1)");
  wo.compression = compression == "none" ? "" : "zstd";
  wo.chunk_size = static_cast<size_t>(chunk_kib) * 1024;
  ro.topics = SplitList(topics);

  return RunWithExitCodes("tp_record", [&]() -> int {
    if (info) return Info(positional[0]);
    if (repair) return Repair(positional[0], positional[1], wo);
    dds.Check();
    ro.Check();
    DdsParticipant participant(dds);
    McapWriter writer(out, wo);
    DdsRecorder recorder(participant, writer, ro);
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    if (!quiet)
      std::fprintf(stderr,
                   "[tp_record] recording domain %d, partition '%s' (ROS 2: %s) to %s (%s)\n",
                   dds.domain_id, dds.partition.c_str(),
                   ro.ros2_partition.empty() ? "no partition" : ro.ros2_partition.c_str(),
                   out.c_str(), participant.config_source().c_str());
    using Clock = std::chrono::steady_clock;
    const auto t0 = Clock::now();
    const double cpu0 = CpuSeconds();
    auto last_tick = t0, last_flush = t0;
    double last_cpu = cpu0;
    int64_t last_bytes = 0;
    std::vector<double> cpu_per_s, mbps;  // per one-second interval
    auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
    while (!g_stop && (duration <= 0 || elapsed() < duration)) {
      recorder.Poll(0.05);
      const auto now = Clock::now();
      if (std::chrono::duration<double>(now - last_flush).count() >= flush_s) {
        writer.FlushChunk();
        last_flush = now;
      }
      const double dt = std::chrono::duration<double>(now - last_tick).count();
      if (dt >= 1.0) {
        const double cpu = CpuSeconds();
        cpu_per_s.push_back((cpu - last_cpu) / dt);
        mbps.push_back(1e-6 * static_cast<double>(recorder.bytes() - last_bytes) / dt);
        last_cpu = cpu;
        last_bytes = recorder.bytes();
        last_tick = now;
        if (!quiet) {
          std::string line;
          for (const RecordedTopic& t : recorder.Topics())
            line += " " + t.topic + " " + std::to_string(t.messages);
          std::fprintf(stderr,
                       "[tp_record] %.0f s: %lld messages, %.1f MB (%.2f MB/s, cpu %.1f%%):%s\n",
                       elapsed(), static_cast<long long>(recorder.messages()),
                       1e-6 * static_cast<double>(recorder.bytes()), mbps.back(),
                       100.0 * cpu_per_s.back(), line.c_str());
        }
      }
    }
    // A last pass for what arrived with the signal, then the summary.
    recorder.Poll(0.0);
    const double wall = elapsed();
    const double cpu = CpuSeconds() - cpu0;
    writer.Close();
    Json j;
    j["file"] = out;
    j["file_bytes"] = writer.stats().file_bytes;
    j["messages"] = recorder.messages();
    j["message_bytes"] = recorder.bytes();
    j["chunks"] = writer.stats().chunks;
    j["compressed_chunk_bytes"] = writer.stats().compressed_chunk_bytes;
    j["uncompressed_chunk_bytes"] = writer.stats().uncompressed_chunk_bytes;
    j["wall_s"] = wall;
    j["cpu_s"] = cpu;
    const double rate = 1e-6 * static_cast<double>(recorder.bytes()) / std::max(wall, 1e-9);
    j["mb_per_s"] = rate;
    j["cpu_fraction_of_one_core"] = cpu / std::max(wall, 1e-9);
    // CPU per 10 MB/s of stream: the share of one core that 10 MB/s would cost at this rate.
    j["cpu_percent_per_10mbps"] = rate > 0 ? 100.0 * (cpu / wall) * (10.0 / rate) : 0.0;
    // Per second of steady stream: the seconds that carried at least half the median rate of
    // the seconds with data (the first and last, partly idle, would inflate the ratio).
    std::vector<double> busy, per10;
    for (double m : mbps)
      if (m > 0) busy.push_back(m);
    const double steady = busy.empty() ? 0.0 : 0.5 * Percentile(busy, 0.5);
    for (size_t i = 0; i < cpu_per_s.size(); ++i)
      if (mbps[i] > 0 && mbps[i] >= steady) per10.push_back(100.0 * cpu_per_s[i] * 10.0 / mbps[i]);
    j["per_second"] = {{"cpu_percent", ToJson(Summarize(cpu_per_s), 100.0)},
                       {"mb_per_s", ToJson(Summarize(mbps))},
                       {"cpu_percent_per_10mbps", ToJson(Summarize(per10))}};
    int64_t lost = 0;
    Json tj = Json::object();
    for (const RecordedTopic& t : recorder.Topics()) {
      tj[t.topic] = {{"dds_topic", t.dds_topic}, {"type", t.type},
                     {"reliable", t.reliable},   {"transient_local", t.transient_local},
                     {"messages", t.messages},   {"bytes", t.bytes},
                     {"lost", t.lost},           {"rejected", t.rejected}};
      lost += t.lost + t.rejected;
    }
    j["topics"] = tj;
    j["dds_lost"] = lost;
    if (!stats_json.empty()) WriteJsonFile(stats_json, j);
    if (json) std::printf("%s\n", DumpJson(j).c_str());
    if (!quiet)
      std::fprintf(stderr,
                   "[tp_record] %s: %lld messages, %.1f MB in %.1f s; %llu chunks, %.1f MB file; "
                   "cpu %.1f%% of one core (%.2f%% per 10 MB/s); DDS lost %lld\n",
                   out.c_str(), static_cast<long long>(recorder.messages()),
                   1e-6 * static_cast<double>(recorder.bytes()), wall,
                   static_cast<unsigned long long>(writer.stats().chunks),
                   1e-6 * static_cast<double>(writer.stats().file_bytes), 100.0 * cpu / wall,
                   j["cpu_percent_per_10mbps"].get<double>(), static_cast<long long>(lost));
    return kExitOk;
  });
}
