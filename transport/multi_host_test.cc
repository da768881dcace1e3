// Several hosts: two publishers (tp_publish_synthetic) and a listener (tp_listen), each in its own
// network namespace, joined by veth pairs to a bridge in the listener's namespace (10.213.7.0/24).
// Every process gets a Cyclone configuration naming only its namespace's interface and its peers,
// multicast off, so nothing leaves the namespaces. Checks that every region of both sources
// arrives, and that SIGKILLing one publisher is noticed while the other keeps flowing.
// The namespaces are removed in TearDown (also when a check fails) and stale ones of dead test
// processes at SetUp. Skips, saying why, where namespaces cannot be created (not root, no `ip`).
#include <gtest/gtest.h>
#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/json.h"
#include "core/subprocess.h"
#include "core/test_support.h"

namespace {

double Monotonic() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int Sh(const std::string& cmd) { return std::system((cmd + " >/dev/null 2>&1").c_str()); }

std::string ReadFile(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// The number at `key` of the first JSON object named `object` (searched depth first; "" = the
// top level) of a tool's --json summary; NaN when absent, null or not JSON.
const tp::Json* FindObject(const tp::Json& j, const std::string& name) {
  if (!j.is_object()) return nullptr;
  for (const auto& it : j.items()) {
    if (it.key() == name && it.value().is_object()) return &it.value();
    if (const tp::Json* r = FindObject(it.value(), name)) return r;
  }
  return nullptr;
}

double JsonNumber(const std::string& text, const std::string& object, const std::string& key) {
  const tp::Json j = tp::Json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return NAN;
  const tp::Json* o = object.empty() ? &j : FindObject(j, object);
  if (o == nullptr || !o->contains(key) || !(*o)[key].is_number()) return NAN;
  return (*o)[key].get<double>();
}

std::string CycloneConfig(const std::string& iface, const std::vector<std::string>& peers) {
  std::string x =
      "<CycloneDDS xmlns=\"https://cdds.io/config\"><Domain "
      "id=\"any\"><General><Interfaces><NetworkInterface name=\"" +
      iface +
      "\"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery>"
      "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>32</"
      "MaxAutoParticipantIndex><Peers>";
  for (const std::string& p : peers) x += "<Peer address=\"" + p + "\"/>";
  return x + "</Peers></Discovery></Domain></CycloneDDS>";
}

// A tool in a namespace, stdout to `out`, stderr to `out`.err; killed at destruction.
tp::Subprocess Process(const std::vector<std::string>& args, const std::string& out) {
  tp::SubprocessOptions o;
  o.stdout_path = out;
  o.stderr_path = out + ".err";
  return tp::Subprocess(args, o);
}

class MultiHost : public ::testing::Test {
 protected:
  void SetUp() override {
    if (geteuid() != 0)
      TP_SKIP_OR_FAIL("network namespaces need root (ip netns add); skipping the multi-host test");
    if (Sh("ip -V") != 0)
      TP_SKIP_OR_FAIL("the `ip` tool (iproute2) is missing; skipping the multi-host test");
    RemoveStale();
    tag_ = "tpmh" + std::to_string(getpid() % 100000);
    dir_ = tp::testing::MakeTempDir("tp_multi_host");
    const std::string a = tag_ + "a", b = tag_ + "b", l = tag_ + "l";
    ns_ = {a, b, l};
    bool ok = true;
    for (const std::string& ns : ns_) ok = ok && Sh("ip netns add " + ns) == 0;
    created_ = true;
    // veth <tag>va (in a) <-> <tag>la (in l), likewise b; the l ends on bridge <tag>br
    // (10.213.7.3).
    for (const char* side : {"a", "b"}) {
      const std::string host = tag_ + side, there = tag_ + "v" + side, here = tag_ + "l" + side;
      ok = ok && Sh("ip link add " + there + " netns " + host + " type veth peer name " + here +
                    " netns " + l) == 0;
      ok = ok && Sh("ip -n " + host + " addr add 10.213.7." +
                    std::string(side[0] == 'a' ? "1" : "2") + "/24 dev " + there) == 0;
      ok = ok && Sh("ip -n " + host + " link set " + there + " up") == 0 &&
           Sh("ip -n " + host + " link set lo up") == 0;
    }
    const std::string br = tag_ + "br";
    ok = ok && Sh("ip -n " + l + " link add " + br + " type bridge") == 0;
    for (const char* side : {"a", "b"}) {
      const std::string here = tag_ + "l" + side;
      ok = ok && Sh("ip -n " + l + " link set " + here + " master " + br) == 0 &&
           Sh("ip -n " + l + " link set " + here + " up") == 0;
    }
    ok = ok && Sh("ip -n " + l + " addr add 10.213.7.3/24 dev " + br) == 0 &&
         Sh("ip -n " + l + " link set " + br + " up") == 0 &&
         Sh("ip -n " + l + " link set lo up") == 0;
    if (!ok)
      TP_SKIP_OR_FAIL(
          "could not create network namespaces / veth pairs / a bridge here; skipping the "
          "multi-host test");
    WriteConfig("a", tag_ + "va", {"10.213.7.3"});
    WriteConfig("b", tag_ + "vb", {"10.213.7.3"});
    WriteConfig("l", br, {"10.213.7.1", "10.213.7.2"});
  }
  void TearDown() override {
    if (!created_) return;
    for (const std::string& ns : ns_)
      Sh("ip netns del " + ns);  // takes its veth ends and the bridge with it
  }
  // Namespaces left by test processes that died before TearDown.
  static void RemoveStale() {
    FILE* p = popen("ip netns list 2>/dev/null", "r");
    if (!p) return;
    char line[256];
    std::vector<std::string> stale;
    const std::regex re(R"(^tpmh(\d+)[abl]\b)");
    while (fgets(line, sizeof line, p)) {
      std::cmatch m;
      if (std::regex_search(line, m, re) && kill(std::stoi(m[1]), 0) != 0)
        stale.push_back(std::string(m[0]));
    }
    pclose(p);
    for (const std::string& ns : stale) Sh("ip netns del " + ns);
  }
  void WriteConfig(const std::string& who, const std::string& iface,
                   const std::vector<std::string>& peers) {
    std::ofstream(dir_ + "/" + who + ".xml") << CycloneConfig(iface, peers);
  }
  // `ip netns exec <ns> env CYCLONEDDS_URI=... <program> args...` (exec all the way: same pid).
  std::vector<std::string> InNamespace(const std::string& who, const std::string& program,
                                       std::vector<std::string> args) {
    std::vector<std::string> v = {"ip",   "netns",
                                  "exec", tag_ + who,
                                  "env",  "CYCLONEDDS_URI=file://" + dir_ + "/" + who + ".xml",
                                  program};
    v.insert(v.end(), args.begin(), args.end());
    return v;
  }

  std::string tag_, dir_;
  std::vector<std::string> ns_;
  bool created_ = false;
};

TEST_F(MultiHost, EveryRegionArrivesAndAKilledPublisherIsNoticed) {
  const std::string partition = "tp_mh";
  // The listener is told the sources: under load a best-effort region can arrive before its node's
  // (reliable) rig, and a source is otherwise only known from its rig.
  tp::Subprocess listener = Process(InNamespace("l", TP_LISTEN,
                                                {"--partition", partition, "--sources", "t0,t1",
                                                 "--duration", "9", "--json", "--quiet"}),
                                    dir_ + "/listen.json");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const std::vector<std::string> common = {
      "--partition", partition, "--rate", "10",         "--regions", "3",      "--points",
      "5000",        "--wait",  "1.5",    "--duration", "5.5",       "--json", "--quiet"};
  auto with = [&](const char* source) {
    std::vector<std::string> v = common;
    v.insert(v.end(), {"--source", source});
    return v;
  };
  tp::Subprocess pub_a =
      Process(InNamespace("a", TP_PUBLISH_SYNTHETIC, with("t0")), dir_ + "/a.json");
  tp::Subprocess pub_b =
      Process(InNamespace("b", TP_PUBLISH_SYNTHETIC, with("t1")), dir_ + "/b.json");
  std::this_thread::sleep_for(std::chrono::milliseconds(3500));  // both publishing for ~2 s
  const double killed_at = Monotonic();
  pub_b.Kill();
  pub_a.Wait();
  listener.Wait();

  const std::string json = ReadFile(dir_ + "/listen.json"), a = ReadFile(dir_ + "/a.json");
  ASSERT_FALSE(json.empty()) << ReadFile(dir_ + "/listen.json.err");
  ASSERT_FALSE(a.empty()) << ReadFile(dir_ + "/a.json.err");
  // Every region of both sources arrived, all of t0's (it ran to the end), none rejected.
  EXPECT_EQ(JsonNumber(json, "t0", "distinct_ids"), 3);
  EXPECT_EQ(JsonNumber(json, "t1", "distinct_ids"), 3);
  const double written_a = JsonNumber(a, "", "regions_written"),
               got_a = JsonNumber(json, "t0", "regions");
  EXPECT_GE(written_a, 3 * 40) << a;
  EXPECT_EQ(got_a, written_a) << "t0: " << got_a << " of " << written_a
                              << " region samples arrived";
  EXPECT_GE(JsonNumber(json, "t1", "regions"), 3 * 10);
  EXPECT_EQ(JsonNumber(json, "", "samples_lost"), 0);
  EXPECT_EQ(JsonNumber(json, "rejected", "unknown_source"), 0);
  // t1 was declared dead after the kill (functional bound: well inside the listener's run),
  // while t0 kept flowing for more than a second after that.
  const double dead_b = JsonNumber(json, "t1", "dead_s");
  ASSERT_GT(dead_b, killed_at) << json;
  RecordProperty("dead_noticed_ms", std::to_string((dead_b - killed_at) * 1e3));
  EXPECT_LT(dead_b - killed_at, 5.0);
  EXPECT_GT(JsonNumber(json, "t0", "last_region_s"), dead_b + 1.0);
  EXPECT_GT(JsonNumber(json, "t0", "dead_s"),
            JsonNumber(json, "t0", "last_region_s") - 0.5);  // t0 only at its orderly end
  std::fprintf(stderr, "multi-host: t0 %g/%g regions, t1 %g, t1 dead %.3f s after SIGKILL\n", got_a,
               written_a, JsonNumber(json, "t1", "regions"), dead_b - killed_at);
}

}  // namespace
