#include "transport/dds_participant.h"

#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>

#include "core/check.h"
#include "tp_transport.h"  // generated from idl/tp_transport.idl
#include "transport/qos_profiles.h"

namespace tp::transport {
namespace {

// Domains this process created in code, shared by its participants on the same id.
struct DomainEntry {
  dds_entity_t domain = 0;
  int users = 0;
};
std::mutex& DomainMutex() {
  static std::mutex m;
  return m;
}
std::map<int, DomainEntry>& Domains() {
  static std::map<int, DomainEntry> d;
  return d;
}

long RmemMax() {
  std::ifstream f("/proc/sys/net/core/rmem_max");
  long v = 0;
  if (f >> v) return v;
  return 0;
}

}  // namespace

dds_return_t DdsCheck(dds_return_t rc, const std::string& what) {
  if (rc < 0) throw DdsError(what + ": " + dds_strretcode(rc));
  return rc;
}

void TakeDiscoveredWriters(dds_entity_t publication_reader,
                           const std::function<void(const char* topic, const char* type,
                                                    const dds_qos_t* qos)>& on_writer) {
  constexpr int kBatch = 16;
  for (;;) {
    void* samples[kBatch] = {};
    dds_sample_info_t info[kBatch];
    const dds_return_t n = DdsCheck(dds_take(publication_reader, samples, info, kBatch, kBatch),
                                    "dds_take(DCPSPublication)");
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      const auto* ep = static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
      if (ep->topic_name != nullptr && ep->type_name != nullptr)
        on_writer(ep->topic_name, ep->type_name, ep->qos);
    }
    if (n > 0) dds_return_loan(publication_reader, samples, n);
    if (n < kBatch) break;
  }
}

void DdsOptions::Check() const {
  TP_THROW_UNLESS(domain_id >= 0 && domain_id <= 230,
                  "DDS option 'domain' = " << domain_id << ": must lie in [0, 230]");
  TP_THROW_UNLESS(!partition.empty(), "DDS option 'partition': empty");
  TP_THROW_UNLESS(partition.find_first_of("*?[]") == std::string::npos,
                  "DDS option 'partition' = '" << partition << "': wildcards are not allowed");
}

std::string EmbeddedLoopbackConfig() {
  // 4 MiB receive buffer where the kernel allows it; asking for more than rmem_max fails.
  const long rmem = RmemMax();
  const long want = 4L << 20;
  const long buffer = rmem > 0 ? std::min(want, rmem) : 0;
  std::ostringstream x;
  x << "<CycloneDDS xmlns=\"https://cdds.io/config\"><Domain id=\"any\">"
       "<General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
       "<AllowMulticast>false</AllowMulticast>"
       "<MaxMessageSize>65500B</MaxMessageSize><FragmentSize>62000B</FragmentSize></General>"
       "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>32</"
       "MaxAutoParticipantIndex>"
       "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>";
  if (buffer > 0) x << "<Internal><SocketReceiveBufferSize min=\"" << buffer << "B\"/></Internal>";
  x << "</Domain></CycloneDDS>";
  return x.str();
}

DdsParticipant::DdsParticipant(const DdsOptions& options) : options_(options) {
  options_.Check();
  const char* env = std::getenv("CYCLONEDDS_URI");
  std::string config;
  if (!options_.config.empty()) {
    config = options_.config;
    config_source_ = "options.config";
  } else if (env != nullptr && env[0] != '\0') {
    config_source_ = std::string("CYCLONEDDS_URI=") + env;
  } else {
    config = EmbeddedLoopbackConfig();
    config_source_ = "embedded loopback";
  }
  if (!config.empty()) {
    std::lock_guard<std::mutex> lock(DomainMutex());
    DomainEntry& entry = Domains()[options_.domain_id];
    if (entry.users == 0) {
      const dds_entity_t d =
          dds_create_domain(static_cast<dds_domainid_t>(options_.domain_id), config.c_str());
      if (d == DDS_RETCODE_PRECONDITION_NOT_MET) {
        entry.domain = 0;  // exists already (created outside this class); use it as it is
      } else {
        DdsCheck(d, "dds_create_domain(" + std::to_string(options_.domain_id) + ", " +
                        config_source_ + ")");
        entry.domain = d;
      }
    }
    ++entry.users;
    holds_domain_ = true;
  }
  try {
    // The participant's lease is what a peer watches for automatic liveliness: a killed process is
    // noticed when it lapses (Cyclone's default is 10 s).
    Qos participant_qos;
    dds_qset_liveliness(participant_qos.get(), DDS_LIVELINESS_AUTOMATIC,
                        ToDuration(kLivelinessLeaseS));
    participant_ =
        DdsCheck(dds_create_participant(static_cast<dds_domainid_t>(options_.domain_id),
                                        participant_qos.get(), nullptr),
                 "dds_create_participant(domain " + std::to_string(options_.domain_id) + ")");
    Qos pq;
    const char* parts[] = {options_.partition.c_str()};
    dds_qset_partition(pq.get(), 1, parts);
    publisher_ =
        DdsCheck(dds_create_publisher(participant_, pq.get(), nullptr), "dds_create_publisher");
    subscriber_ =
        DdsCheck(dds_create_subscriber(participant_, pq.get(), nullptr), "dds_create_subscriber");
    auto topic = [&](const dds_topic_descriptor_t* desc, const char* name) {
      return DdsCheck(dds_create_topic(participant_, desc, name, nullptr, nullptr),
                      std::string("dds_create_topic(") + name + ")");
    };
    regions_topic_ = topic(&tp_dds_Region_desc, kRegionsTopic);
    removed_topic_ = topic(&tp_dds_RegionRemoved_desc, kRemovedTopic);
    background_topic_ = topic(&tp_dds_Region_desc, kBackgroundTopic);
    rig_topic_ = topic(&tp_dds_RigCalibration_desc, kRigTopic);
    status_topic_ = topic(&tp_dds_NodeStatus_desc, kStatusTopic);
  } catch (...) {
    Release();
    throw;
  }
}

DdsParticipant::~DdsParticipant() { Release(); }

void DdsParticipant::Release() {
  if (participant_ > 0) {
    dds_delete(participant_);  // deletes everything below it
    participant_ = 0;
  }
  if (holds_domain_) {
    std::lock_guard<std::mutex> lock(DomainMutex());
    DomainEntry& entry = Domains()[options_.domain_id];
    if (--entry.users == 0) {
      if (entry.domain > 0) dds_delete(entry.domain);
      Domains().erase(options_.domain_id);
    }
    holds_domain_ = false;
  }
}

}  // namespace tp::transport
