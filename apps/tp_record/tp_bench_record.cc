// tp_bench_record: what recording costs (issue 18 target: no drop and p95 under 5 % of one core
// per 10 MB/s). One synthetic stream (tp_publish_synthetic) on loopback DDS, received at the same
// time by
//   - tp_record (zstd chunks, the default),
//   - tp_record --compression none (the same recorder without compression),
//   - tp_listen (the project's own subscriber, which decodes every region: the peer that receives
//     the same stream on equal terms),
// each a separate process whose CPU time (user + system) is taken from getrusage(RUSAGE_CHILDREN)
// as it is reaped. Drops: regions published (tp_publish_synthetic --json) minus regions recorded
// (tp_record --stats-json). Prints JSON (--json) or a table; asserts nothing about time.
//
//   tp_bench_record --seconds 10 --rate 30 --regions 4 --points 30000 --json
//
// Exit codes: 0 ok, 1 failure (a child failed), 2 usage.
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/subprocess.h"

using namespace tp;

namespace {

double ChildrenCpuS() {
  rusage ru{};
  getrusage(RUSAGE_CHILDREN, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

std::string BinDir(const char* argv0) {
  return std::filesystem::absolute(argv0).parent_path().string();
}

}  // namespace

int main(int argc, char** argv) {
  ArgParser args("tp_bench_record",
                 "CPU time and drops of tp_record against tp_listen on one synthetic DDS stream.");
  double seconds = 10, rate = 30;
  int regions = 4, points = 30000, domain = 0;
  std::string out_dir = "out/bench_record", codec = "zstd";
  bool json = false;
  args.AddDouble("--seconds", &seconds, "S", "seconds of stream");
  args.AddDouble("--rate", &rate, "HZ", "frames per second");
  args.AddInt("--regions", &regions, "N", "regions per frame");
  args.AddInt("--points", &points, "N", "points per region");
  args.AddString("--codec", &codec, "NAME",
                 "region codec of the publisher (zstd, lz4, quant, raw: raw sends 15 B/point)");
  args.AddInt("--domain", &domain, "ID", "DDS domain id");
  args.AddString("--out", &out_dir, "DIR", "folder for the recordings and their stats");
  args.AddFlag("--json", &json, "print the result as JSON on stdout");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  if (seconds <= 0 || rate <= 0 || regions < 1 || points < 1) {
    std::fprintf(stderr, "tp_bench_record: --seconds, --rate, --regions, --points must be > 0\n");
    return kExitUsage;
  }
  return RunWithExitCodes("tp_bench_record", [&]() -> int {
    std::filesystem::create_directories(out_dir);
    const std::string bin = BinDir(argv[0]);
    const std::string partition = "bench_record_" + std::to_string(getpid());
    const std::string dom = std::to_string(domain);
    struct Child {
      std::string name;
      std::vector<std::string> argv;
      std::string stats;  // tp_record --stats-json
    };
    std::vector<Child> children = {
        {"tp_record (zstd)",
         {bin + "/tp_record", "--domain", dom, "--partition", partition, "--out",
          out_dir + "/zstd.mcap", "--stats-json", out_dir + "/zstd.json", "--quiet"},
         out_dir + "/zstd.json"},
        {"tp_record (no compression)",
         {bin + "/tp_record", "--domain", dom, "--partition", partition, "--compression", "none",
          "--out", out_dir + "/none.mcap", "--stats-json", out_dir + "/none.json", "--quiet"},
         out_dir + "/none.json"},
        {"tp_listen (peer: receives and decodes)",
         {bin + "/tp_listen", "--domain", dom, "--partition", partition, "--duration",
          std::to_string(seconds + 30)},
         ""}};
    std::vector<Subprocess> procs;
    for (const Child& c : children) {
      SubprocessOptions o;
      o.stdout_path = out_dir + "/" + std::to_string(procs.size()) + ".out";
      o.stderr_path = out_dir + "/" + std::to_string(procs.size()) + ".err";
      procs.emplace_back(c.argv, o);
    }
    std::this_thread::sleep_for(std::chrono::seconds(2));  // discovery
    SubprocessOptions po;
    po.stdout_path = out_dir + "/publisher.json";
    po.stderr_path = out_dir + "/publisher.err";
    double cpu_before = ChildrenCpuS();
    Subprocess pub({bin + "/tp_publish_synthetic", "--domain", dom, "--partition", partition,
                    "--source", "t0", "--rate", std::to_string(rate), "--regions",
                    std::to_string(regions), "--points", std::to_string(points), "--codec", codec,
                    "--duration", std::to_string(seconds), "--json", "--quiet"},
                   po);
    const ExitStatus ps = pub.Wait();
    TP_THROW_UNLESS(ps.exited && ps.code == 0, "tp_publish_synthetic: " << ps.ToString());
    double cpu_after = ChildrenCpuS();
    const double publisher_cpu = cpu_after - cpu_before;
    const Json published = ReadJsonFile(po.stdout_path);
    std::this_thread::sleep_for(std::chrono::seconds(1));  // the last samples
    Json result;
    result["stream"] = {
        {"seconds", seconds},
        {"rate_hz", rate},
        {"regions_per_frame", regions},
        {"points_per_region", points},
        {"regions_published", published["regions_written"]},
        {"payload_mb_per_s", 1e-6 * published["payload_bytes"].get<double>() / seconds},
        {"publisher_cpu_s", publisher_cpu}};
    Json rows = Json::array();
    for (size_t i = 0; i < procs.size(); ++i) {
      procs[i].Signal(SIGINT);
      cpu_before = ChildrenCpuS();
      const ExitStatus st = procs[i].Wait();
      cpu_after = ChildrenCpuS();
      TP_THROW_UNLESS(st.exited && st.code == 0, children[i].name << ": " << st.ToString());
      Json row;
      row["name"] = children[i].name;
      row["cpu_s"] = cpu_after - cpu_before;
      // The stream lasted `seconds`; the children ran ~3 s longer, idle (counted in cpu_s).
      row["cpu_percent_of_one_core_during_stream"] = 100.0 * (cpu_after - cpu_before) / seconds;
      if (!children[i].stats.empty()) {
        const Json s = ReadJsonFile(children[i].stats);
        const int64_t recorded = s["topics"].contains("tp_regions")
                                     ? s["topics"]["tp_regions"]["messages"].get<int64_t>()
                                     : 0;
        const double mbps = 1e-6 * s["message_bytes"].get<double>() / seconds;
        row["mb_per_s_recorded"] = mbps;
        row["regions_recorded"] = recorded;
        row["regions_dropped"] = published["regions_written"].get<int64_t>() - recorded;
        row["dds_lost"] = s["dds_lost"];
        row["file_bytes"] = s["file_bytes"];
        row["cpu_percent_per_10mbps"] =
            mbps > 0 ? 100.0 * (cpu_after - cpu_before) / seconds * 10.0 / mbps : 0.0;
        row["per_second_cpu_percent_per_10mbps"] = s["per_second"]["cpu_percent_per_10mbps"];
      } else {
        const double mbps = result["stream"]["payload_mb_per_s"];
        row["cpu_percent_per_10mbps"] =
            mbps > 0 ? 100.0 * (cpu_after - cpu_before) / seconds * 10.0 / mbps : 0.0;
      }
      rows.push_back(row);
    }
    result["processes"] = rows;
    if (json) {
      std::printf("%s\n", DumpJson(result).c_str());
    } else {
      std::printf("stream: %.1f MB/s payload, %lld regions\n",
                  result["stream"]["payload_mb_per_s"].get<double>(),
                  static_cast<long long>(published["regions_written"].get<int64_t>()));
      for (const Json& r : rows)
        std::printf("%-40s cpu %.2f s, %.2f%% of a core, %.2f%% per 10 MB/s\n",
                    r["name"].get<std::string>().c_str(), r["cpu_s"].get<double>(),
                    r["cpu_percent_of_one_core_during_stream"].get<double>(),
                    r["cpu_percent_per_10mbps"].get<double>());
    }
    return kExitOk;
  });
}
