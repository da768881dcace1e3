// The Cyclone DDS participant every transport object hangs off, its configuration, and the topics.
//
// Configuration (DEPENDENCIES.md, "keep every test on loopback"): when DdsOptions::config is empty
// and CYCLONEDDS_URI is unset, the participant's domain is created in code from the embedded
// loopback configuration (EmbeddedLoopbackConfig: unicast on lo, multicast off, peer 127.0.0.1,
// large-sample settings clamped to the kernel's net.core.rmem_max). With CYCLONEDDS_URI set,
// Cyclone reads that; with DdsOptions::config set (XML or file://URI), that is used. See
// transport/README.md for a real LAN (config/lan.example.xml).
//
// Ownership (as in Cyclone's examples): the participant owns everything created under it; deleting
// it deletes every publisher, subscriber, reader, writer and condition. Domains created in code are
// shared by all participants of the process on that domain id and deleted with the last of them.
// Every DDS return code is checked; a failure throws DdsError naming the call and the entity.
#pragma once

#include <dds/dds.h>

#include <functional>
#include <stdexcept>
#include <string>

namespace tp::transport {

class DdsError : public std::runtime_error {
 public:
  explicit DdsError(const std::string& what) : std::runtime_error(what) {}
};

// Throws DdsError("<what>: <dds_strretcode(rc)>") when rc < 0; returns rc otherwise.
dds_return_t DdsCheck(dds_return_t rc, const std::string& what);

// Takes every sample waiting on a reader of Cyclone's DCPSPublication built-in topic and calls
// on_writer(topic name, type name, the writer's QoS) for each valid one with both names set (the
// discovery step of tp_record and tp_foxglove). Throws DdsError when the take fails.
void TakeDiscoveredWriters(dds_entity_t publication_reader,
                           const std::function<void(const char* topic, const char* type,
                                                    const dds_qos_t* qos)>& on_writer);

// Topic names (one place).
inline constexpr const char* kRegionsTopic = "tp_regions";
inline constexpr const char* kRemovedTopic = "tp_region_removed";
inline constexpr const char* kBackgroundTopic = "tp_background";
inline constexpr const char* kRigTopic = "tp_rig";
inline constexpr const char* kStatusTopic = "tp_status";

struct DdsOptions {
  int domain_id = 0;             // DDS domain id, 0..230
  std::string partition = "tp";  // DDS partition of every publisher and subscriber
  std::string
      config;  // Cyclone XML or file:// URI; empty: $CYCLONEDDS_URI, else the embedded loopback
  // Throws InputError naming the field.
  void Check() const;
};

// The built-in loopback configuration with large-sample settings (MaxMessageSize 65500 B,
// FragmentSize 62000 B, socket receive buffer min(4 MiB, net.core.rmem_max)).
std::string EmbeddedLoopbackConfig();

class DdsParticipant {
 public:
  explicit DdsParticipant(const DdsOptions& options);
  ~DdsParticipant();
  DdsParticipant(const DdsParticipant&) = delete;
  DdsParticipant& operator=(const DdsParticipant&) = delete;

  dds_entity_t participant() const { return participant_; }
  dds_entity_t publisher() const { return publisher_; }    // in options().partition
  dds_entity_t subscriber() const { return subscriber_; }  // in options().partition
  dds_entity_t regions_topic() const { return regions_topic_; }
  dds_entity_t removed_topic() const { return removed_topic_; }
  dds_entity_t background_topic() const { return background_topic_; }
  dds_entity_t rig_topic() const { return rig_topic_; }
  dds_entity_t status_topic() const { return status_topic_; }
  const DdsOptions& options() const { return options_; }
  // "embedded loopback", "CYCLONEDDS_URI=<value>" or "options.config".
  const std::string& config_source() const { return config_source_; }

 private:
  void Release();

  DdsOptions options_;
  std::string config_source_;
  bool holds_domain_ = false;
  dds_entity_t participant_ = 0, publisher_ = 0, subscriber_ = 0;
  dds_entity_t regions_topic_ = 0, removed_topic_ = 0, background_topic_ = 0, rig_topic_ = 0,
               status_topic_ = 0;
};

}  // namespace tp::transport
