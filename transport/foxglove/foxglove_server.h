// A Foxglove WebSocket protocol server (issue 18 part 5; subprotocol "foxglove.websocket.v1",
// github.com/foxglove/ws-protocol docs/spec.md), written on POSIX sockets and websocket.h (RFC
// 6455), so Foxglove ("Open connection" -> Foxglove WebSocket, ws://localhost:8765) shows our
// streams live.
//
// Protocol (server side, what is implemented):
//   on connect     serverInfo {name, capabilities: [], supportedEncodings: [], metadata, sessionId}
//                  then one advertise with every channel (possibly empty)
//   AddChannel     advertise {channels: [{id, topic, encoding, schemaName, schema,
//                  schemaEncoding}]} to every client; ids count from 1 and are never reused
//   RemoveChannel  unadvertise {channelIds: [id]}; the clients' subscriptions to it end
//   client         subscribe {subscriptions: [{id, channelId}]}, unsubscribe {subscriptionIds}
//   Publish        binary Message Data to each subscribed client: 0x01, u32 subscription id,
//                  u64 log time (ns), payload (all little-endian)
//   SendStatus     status {level 0 info / 1 warning / 2 error, message} to every client
// A client's error (unknown channel or subscription id, a reused subscription id, a second
// subscription to a channel, JSON that is not an object with "op", an unsupported op, a binary
// message: the server has no clientPublish capability) is answered with a status of level 2 naming
// it; the client stays connected. A WebSocket protocol violation (an unmasked frame, a bad opcode,
// a frame over max_client_message_bytes) gets a status naming it, then a close frame (1002 or
// 1009), and the connection is closed. An HTTP request that is not a valid WebSocket handshake
// offering foxglove.websocket.v1 gets "HTTP/1.1 400 Bad Request" with the reason as its body.
//
// Latched channels (FoxgloveChannel::latched, for /tf_static): the server keeps the last message
// and sends it to each new subscriber, as a transient-local DDS reader would get it.
//
// Threads and flow control: one I/O thread (poll) owns the sockets. Publish, AddChannel,
// RemoveChannel and SendStatus may be called from any thread; they take one mutex for the time it
// takes to append to per-client queues (never during a socket call) and wake the I/O thread
// through an eventfd. Each client has a bounded queue of data messages (max_queue_messages and
// max_queue_bytes): when a message would exceed it, the oldest queued data messages of that client
// are dropped and counted (stats().clients[i].dropped), so a slow or stalled client never holds
// the publisher back nor the other clients. Control messages (JSON) are not dropped; a client with
// more than kMaxControlBacklog of them pending is disconnected. Not for the 1 kHz haptic thread:
// Publish copies the payload once and may allocate.
//
// Binding: options.address (default 127.0.0.1, loopback only); "0.0.0.0" serves every interface.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "transport/foxglove/websocket.h"

namespace tp::transport::foxglove {

inline constexpr const char* kFoxgloveSubprotocol = "foxglove.websocket.v1";
inline constexpr size_t kMaxControlBacklog = 4096;

struct FoxgloveServerOptions {
  std::string address = "127.0.0.1";           // IPv4 address to bind
  int port = 8765;                             // 0: any free port (see FoxgloveServer::port())
  std::string name = "tp";                     // serverInfo's name
  size_t max_queue_messages = 64;              // per client: queued data messages, then drop oldest
  size_t max_queue_bytes = 64u << 20;          // per client: queued data bytes, then drop oldest
  int max_clients = 32;                        // further connections are refused (closed at once)
  size_t max_client_message_bytes = 1u << 20;  // a larger client message is a protocol error
  double close_timeout_s = 2.0;       // a closing client that does not take its last bytes is cut
  double handshake_timeout_s = 10.0;  // a connection with no complete handshake by then is cut
  // Throws tp::InputError naming the field.
  void Check() const;
};

struct FoxgloveChannel {
  std::string topic;                        // "/tp/scene/points"
  std::string encoding = "cdr";             // message encoding: "cdr", "json"
  std::string schema_name;                  // "sensor_msgs/msg/PointCloud2"
  std::string schema;                       // ros2msg text, or a JSON schema
  std::string schema_encoding = "ros2msg";  // "ros2msg", "jsonschema"; "" leaves it out
  bool latched = false;                     // new subscribers get the last message
};

struct FoxgloveClientStats {
  int id = 0;        // the server's connection number, from 1
  std::string peer;  // "127.0.0.1:50312"
  int subscriptions = 0;
  int64_t messages_queued = 0;                 // data messages put in its queue
  int64_t messages_sent = 0;                   // data messages written completely to its socket
  int64_t dropped = 0;                         // data messages dropped from its full queue
  int64_t bytes_sent = 0;                      // all bytes written to its socket
  size_t queue_messages = 0, queue_bytes = 0;  // data messages waiting now
  int64_t errors_sent = 0;                     // status messages of level 2 sent to it
};

struct FoxgloveServerStats {
  int64_t connections = 0;          // accepted TCP connections
  int64_t handshakes_rejected = 0;  // answered with HTTP 400
  int64_t protocol_errors = 0;      // connections closed for a WebSocket protocol violation
  int64_t client_errors = 0;        // status errors sent for bad subscribe/unsubscribe/op
  int64_t published = 0;            // Publish calls
  int64_t dropped = 0;              // data messages dropped, all clients
  int64_t refused = 0;              // connections over max_clients
  int64_t handshake_timeouts = 0;   // connections cut for no handshake in handshake_timeout_s
  std::vector<FoxgloveClientStats> clients;  // open WebSocket connections now
};

class FoxgloveServer {
 public:
  // Binds and listens, then starts the I/O thread. Throws tp::InputError for bad options or an
  // address that is not IPv4, std::runtime_error naming address and port when bind/listen fail.
  explicit FoxgloveServer(const FoxgloveServerOptions& options = {});
  // Closes every connection (close frame 1001, best effort) and joins the thread.
  ~FoxgloveServer();
  FoxgloveServer(const FoxgloveServer&) = delete;
  FoxgloveServer& operator=(const FoxgloveServer&) = delete;

  int port() const { return port_; }
  const FoxgloveServerOptions& options() const { return options_; }

  // Advertises a channel; returns its id. Throws tp::InputError when topic or encoding is empty.
  uint32_t AddChannel(const FoxgloveChannel& channel);
  // Unadvertises it (unknown ids are ignored).
  void RemoveChannel(uint32_t channel_id);
  // Whether any client is subscribed to the channel (skip encoding work otherwise).
  bool HasSubscribers(uint32_t channel_id) const;
  // Queues the message for every client subscribed to the channel (and keeps it when latched).
  // Unknown channel ids are ignored. Never blocks on a socket.
  void Publish(uint32_t channel_id, uint64_t log_time_ns, const void* data, size_t size);
  void Publish(uint32_t channel_id, uint64_t log_time_ns,
               std::shared_ptr<const std::vector<uint8_t>> payload);
  // A status message to every connected client.
  void SendStatus(int level, const std::string& message);

  FoxgloveServerStats stats() const;

 private:
  struct Frame {
    std::string head;                                  // WebSocket header (+ text payload)
    std::shared_ptr<const std::vector<uint8_t>> body;  // shared payload of a data message
    bool data = false;                                 // droppable Message Data
    size_t size() const { return head.size() + (body ? body->size() : 0); }
  };
  enum class State { kHandshake, kOpen, kClosing };
  struct Client {
    int fd = -1;
    FoxgloveClientStats st;
    // Guarded by mutex_ (Publish reads and appends).
    State state = State::kHandshake;
    std::deque<Frame> queue;
    size_t control_pending = 0;
    std::map<uint32_t, uint32_t> subscriptions;  // subscription id -> channel id
    std::map<uint32_t, uint32_t> by_channel;     // channel id -> subscription id
    // I/O thread only.
    std::string request;  // handshake bytes so far
    WsDecoder decoder;
    Frame current;  // being written
    size_t current_offset = 0;
    bool has_current = false;
    double closing_since = 0;
    double accepted_at = 0;
    bool shut_down = false;  // FIN sent after the last byte
  };
  struct Channel {
    FoxgloveChannel info;
    std::shared_ptr<const std::vector<uint8_t>> last;  // latched
    uint64_t last_time = 0;
  };

  void Run();
  void Wake();
  void Accept();
  void Read(Client* c);
  bool Write(Client* c);  // false: the connection failed
  void HandleHandshake(Client* c);
  void HandleText(Client* c, const std::string& text);
  // Queue helpers, call with mutex_ held.
  void QueueControlLocked(Client* c, const std::string& frame);
  void QueueTextLocked(Client* c, const std::string& json);
  void QueueErrorLocked(Client* c, const std::string& message);
  void QueueDataLocked(Client* c, uint32_t subscription, uint64_t time,
                       const std::shared_ptr<const std::vector<uint8_t>>& payload);
  std::string AdvertiseJsonLocked(const std::vector<uint32_t>& ids) const;
  void CloseClient(int fd);

  FoxgloveServerOptions options_;
  int listen_fd_ = -1, wake_fd_ = -1, port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  mutable std::mutex mutex_;
  std::map<int, std::unique_ptr<Client>> clients_;  // by fd
  std::map<uint32_t, Channel> channels_;
  uint32_t next_channel_ = 1;
  int next_client_ = 1;
  FoxgloveServerStats totals_;  // counters; clients filled in stats()
  std::string session_id_;
};

}  // namespace tp::transport::foxglove
