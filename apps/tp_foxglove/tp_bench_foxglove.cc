// tp_bench_foxglove: the Foxglove WebSocket server's cost (issue 18 part 5), JSON on stdout.
//
// Two streams, each for --seconds: a point cloud of --cloud-kb kB at --cloud-hz, and small
// messages of --small-bytes at --small-hz; --clients subscribers read every message in their own
// threads. For each stream:
//   server: FoxgloveServer::Publish from a publisher thread, the server's I/O thread writes;
//   tcp_floor (the peer in the same run): the same WebSocket frames written by the publisher thread
//     with blocking send() on plain loopback TCP sockets to the same readers, no queue and no
//     poll: what moving those bytes through the kernel costs at the least.
// Measured: MB/s delivered (all clients), CPU of the process less the readers' threads
// (CLOCK_THREAD_CPUTIME_ID), i.e. publisher + server, in % of one core and % per MB/s; latency
// publish -> client receive (CLOCK_REALTIME at Publish in the log time, at the reader after the
// frame is decoded) p50/p95/max; messages dropped.
// No other Foxglove server is installed on this machine to compare with.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "core/cli.h"
#include "core/json.h"
#include "core/stats.h"
#include "transport/foxglove/foxglove_server.h"
#include "transport/foxglove/foxglove_test_client.h"
#include "transport/foxglove/websocket.h"

using namespace tp;
using namespace tp::transport::foxglove;

namespace {

int64_t RealNs() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return int64_t{ts.tv_sec} * 1000000000 + ts.tv_nsec;
}

double ThreadCpuS() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double ProcessCpuS() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

struct Stream {
  std::string name;
  size_t bytes = 0;
  double hz = 0;
};

struct ReaderResult {
  std::vector<double> latency_ms;
  int64_t bytes = 0, messages = 0;
  double cpu_s = 0;
};

// Reads Message Data frames (server frames: unmasked) from `c` until `expected` or a timeout.
void ReadFrames(testing::TestClient* c, int64_t expected, ReaderResult* r) {
  const double cpu0 = ThreadCpuS();
  WsMessage m;
  while (r->messages < expected && c->Next(&m, 3.0)) {
    if (m.opcode != WsOpcode::kBinary || m.payload.size() < 13) continue;
    const int64_t now = RealNs();
    uint64_t t = 0;
    for (int i = 0; i < 8; ++i) t |= uint64_t{static_cast<uint8_t>(m.payload[5 + i])} << (8 * i);
    r->latency_ms.push_back(1e-6 * static_cast<double>(now - static_cast<int64_t>(t)));
    r->bytes += static_cast<int64_t>(m.payload.size());
    ++r->messages;
  }
  r->cpu_s = ThreadCpuS() - cpu0;
}

Json Summarise(const std::string& mode, const Stream& s, double wall, double cpu,
               std::vector<ReaderResult>& readers, int64_t published, int64_t dropped) {
  std::vector<double> lat;
  int64_t bytes = 0, received = 0;
  double reader_cpu = 0;
  for (ReaderResult& r : readers) {
    lat.insert(lat.end(), r.latency_ms.begin(), r.latency_ms.end());
    bytes += r.bytes;
    received += r.messages;
    reader_cpu += r.cpu_s;
  }
  const double own_cpu = cpu - reader_cpu;
  const double mbps = 1e-6 * static_cast<double>(bytes) / wall;
  Json j;
  j["mode"] = mode;
  j["published"] = published;
  j["received"] = received;
  j["dropped"] = dropped;
  j["mb_per_s"] = mbps;
  j["cpu_percent_of_core"] = 100.0 * own_cpu / wall;
  j["cpu_percent_per_mb_per_s"] = mbps > 0 ? 100.0 * own_cpu / wall / mbps : 0.0;
  j["readers_cpu_percent"] = 100.0 * reader_cpu / wall;
  j["latency_ms"] = ToJson(Summarize(lat));
  (void)s;
  return j;
}

// Publishes `n` messages of the stream at its rate through `send` (log time = now).
template <class F>
void Pace(const Stream& s, int64_t n, F send) {
  const auto start = std::chrono::steady_clock::now();
  const auto period = std::chrono::duration<double>(1.0 / s.hz);
  for (int64_t i = 0; i < n; ++i) {
    std::this_thread::sleep_until(start + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                              period * static_cast<double>(i)));
    send(static_cast<uint64_t>(RealNs()));
  }
}

Json RunServer(const Stream& s, double seconds, int clients) {
  FoxgloveServerOptions o;
  o.port = 0;
  o.max_queue_messages = 256;
  FoxgloveServer server(o);
  FoxgloveChannel ch;
  ch.topic = "/bench";
  ch.schema_name = "bench";
  const uint32_t id = server.AddChannel(ch);
  std::vector<std::unique_ptr<testing::TestClient>> cs;
  for (int i = 0; i < clients; ++i) {
    cs.push_back(std::make_unique<testing::TestClient>(server.port()));
    cs.back()->Handshake();
    cs.back()->SendText(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":)" +
                        std::to_string(id) + "}]}");
  }
  for (int w = 0; w < 500 &&
                  [&] {
                    int n = 0;
                    for (const auto& c : server.stats().clients) n += c.subscriptions;
                    return n < clients;
                  }();
       ++w)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const int64_t n = static_cast<int64_t>(seconds * s.hz);
  std::vector<ReaderResult> results(static_cast<size_t>(clients));
  const std::vector<uint8_t> payload(s.bytes, 0x5a);
  const double cpu0 = ProcessCpuS();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> readers;
  for (int i = 0; i < clients; ++i) readers.emplace_back(ReadFrames, cs[i].get(), n, &results[i]);
  Pace(s, n, [&](uint64_t t) { server.Publish(id, t, payload.data(), payload.size()); });
  for (std::thread& t : readers) t.join();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu = ProcessCpuS() - cpu0;
  return Summarise("server", s, wall, cpu, results, n, server.stats().dropped);
}

Json RunTcpFloor(const Stream& s, double seconds, int clients) {
  const int lfd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  bind(lfd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  listen(lfd, 16);
  socklen_t len = sizeof(a);
  getsockname(lfd, reinterpret_cast<sockaddr*>(&a), &len);
  const int port = ntohs(a.sin_port);
  std::vector<std::unique_ptr<testing::TestClient>> cs;
  std::vector<int> fds;
  for (int i = 0; i < clients; ++i) {
    cs.push_back(std::make_unique<testing::TestClient>(port));
    const int fd = accept(lfd, nullptr, nullptr);
    const int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
    fds.push_back(fd);
  }
  const int64_t n = static_cast<int64_t>(seconds * s.hz);
  std::vector<ReaderResult> results(static_cast<size_t>(clients));
  const std::string body(s.bytes, 0x5a);
  const double cpu0 = ProcessCpuS();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> readers;
  for (int i = 0; i < clients; ++i) readers.emplace_back(ReadFrames, cs[i].get(), n, &results[i]);
  Pace(s, n, [&](uint64_t t) {
    std::string frame = EncodeFrameHeader(WsOpcode::kBinary, 13 + body.size());
    frame += static_cast<char>(0x01);
    frame.append(4, '\1');
    for (int i = 0; i < 8; ++i) frame += static_cast<char>((t >> (8 * i)) & 0xFF);
    frame += body;
    for (int fd : fds) {
      size_t off = 0;
      while (off < frame.size()) {
        const ssize_t k = send(fd, frame.data() + off, frame.size() - off, MSG_NOSIGNAL);
        if (k <= 0) break;
        off += static_cast<size_t>(k);
      }
    }
  });
  for (std::thread& t : readers) t.join();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu = ProcessCpuS() - cpu0;
  for (int fd : fds) close(fd);
  close(lfd);
  return Summarise("tcp_floor", s, wall, cpu, results, n, 0);
}

}  // namespace

int main(int argc, char** argv) {
  ArgParser args("tp_bench_foxglove",
                 "The Foxglove WebSocket server's CPU per MB/s and publish->receive latency, "
                 "against plain TCP sends of the same frames; JSON on stdout.");
  double seconds = 5, cloud_hz = 10, small_hz = 1000;
  int cloud_kb = 300, small_bytes = 100, clients = 1, rounds = 1;
  args.AddDouble("--seconds", &seconds, "S", "seconds per stream and mode");
  args.AddInt("--cloud-kb", &cloud_kb, "KB", "point cloud message size (kB)");
  args.AddDouble("--cloud-hz", &cloud_hz, "HZ", "point cloud rate");
  args.AddInt("--small-bytes", &small_bytes, "B", "small message size");
  args.AddDouble("--small-hz", &small_hz, "HZ", "small message rate");
  args.AddInt("--clients", &clients, "N", "subscribed clients");
  args.AddInt("--rounds", &rounds, "N", "repeat each measurement (alternating modes)");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  if (seconds <= 0 || cloud_hz <= 0 || small_hz <= 0 || cloud_kb < 1 || small_bytes < 1 ||
      clients < 1 || clients > 16 || rounds < 1) {
    std::fprintf(stderr, "tp_bench_foxglove: every value must be positive (clients 1..16)\n%s",
                 args.Usage().c_str());
    return kExitUsage;
  }
  return RunWithExitCodes("tp_bench_foxglove", [&]() -> int {
    const Stream streams[] = {{"cloud_" + std::to_string(cloud_kb) + "kB_" +
                                   std::to_string(static_cast<int>(cloud_hz)) + "Hz",
                               static_cast<size_t>(cloud_kb) * 1000, cloud_hz},
                              {"small_" + std::to_string(small_bytes) + "B_" +
                                   std::to_string(static_cast<int>(small_hz)) + "Hz",
                               static_cast<size_t>(small_bytes), small_hz}};
    Json out;
    out["seconds"] = seconds;
    out["clients"] = clients;
    out["peer"] =
        "tcp_floor: the same frames sent with blocking send() on loopback TCP (no Foxglove "
        "server on this machine to compare with)";
    Json js = Json::array();
    for (const Stream& s : streams) {
      for (int r = 0; r < rounds; ++r) {
        Json a = RunServer(s, seconds, clients);
        Json b = RunTcpFloor(s, seconds, clients);
        a["stream"] = s.name;
        b["stream"] = s.name;
        a["round"] = r;
        b["round"] = r;
        std::fprintf(stderr,
                     "[tp_bench_foxglove] %s round %d: server %.2f MB/s cpu %.2f%% "
                     "p50 %.3f ms; tcp_floor cpu %.2f%% p50 %.3f ms\n",
                     s.name.c_str(), r, a["mb_per_s"].get<double>(),
                     a["cpu_percent_of_core"].get<double>(), a["latency_ms"]["p50"].get<double>(),
                     b["cpu_percent_of_core"].get<double>(), b["latency_ms"]["p50"].get<double>());
        js.push_back(a);
        js.push_back(b);
      }
    }
    out["runs"] = js;
    std::printf("%s\n", DumpJson(out).c_str());
    return kExitOk;
  });
}
