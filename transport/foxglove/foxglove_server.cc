#include "transport/foxglove/foxglove_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>

#include "core/check.h"
#include "core/json.h"

namespace tp::transport::foxglove {
namespace {

constexpr size_t kMaxRequestBytes = 16 << 10;  // an HTTP upgrade request head
constexpr int kPollTimeoutMs = 50;

double NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void SetNonBlocking(int fd) {
  const int flags = fcntl(fd, F_GETFL, 0);
  fcntl(fd, F_SETFL, flags | O_NONBLOCK);
}

std::string Text(const Json& j) { return EncodeFrame(WsOpcode::kText, DumpJson(j, -1)); }

}  // namespace

void FoxgloveServerOptions::Check() const {
  TP_THROW_UNLESS(port >= 0 && port <= 65535,
                  "FoxgloveServerOptions.port " << port << ": must lie in 0..65535");
  TP_THROW_UNLESS(max_queue_messages >= 1,
                  "FoxgloveServerOptions.max_queue_messages: must be >= 1");
  TP_THROW_UNLESS(max_queue_bytes >= 1, "FoxgloveServerOptions.max_queue_bytes: must be >= 1");
  TP_THROW_UNLESS(max_clients >= 1,
                  "FoxgloveServerOptions.max_clients " << max_clients << ": must be >= 1");
  TP_THROW_UNLESS(max_client_message_bytes >= 1024,
                  "FoxgloveServerOptions.max_client_message_bytes: must be >= 1024");
  TP_THROW_UNLESS(close_timeout_s > 0, "FoxgloveServerOptions.close_timeout_s: must be > 0");
  TP_THROW_UNLESS(handshake_timeout_s > 0,
                  "FoxgloveServerOptions.handshake_timeout_s: must be > 0");
  in_addr a{};
  TP_THROW_UNLESS(
      inet_pton(AF_INET, address.c_str(), &a) == 1,
      "FoxgloveServerOptions.address '" << address << "': not an IPv4 address (e.g. 127.0.0.1)");
}

FoxgloveServer::FoxgloveServer(const FoxgloveServerOptions& options) : options_(options) {
  options_.Check();
  session_id_ = std::to_string(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count());
  listen_fd_ = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
  const int one = 1;
  setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(options_.port));
  inet_pton(AF_INET, options_.address.c_str(), &addr.sin_addr);
  const std::string where = options_.address + ":" + std::to_string(options_.port);
  if (bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 ||
      listen(listen_fd_, 16) != 0) {
    const std::string e = std::strerror(errno);
    close(listen_fd_);
    throw std::runtime_error("Foxglove server: cannot listen on " + where + ": " + e);
  }
  socklen_t len = sizeof(addr);
  getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  SetNonBlocking(listen_fd_);
  wake_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) {
    close(listen_fd_);
    throw std::runtime_error(std::string("eventfd: ") + std::strerror(errno));
  }
  thread_ = std::thread([this] { Run(); });
}

FoxgloveServer::~FoxgloveServer() {
  stop_ = true;
  Wake();
  if (thread_.joinable()) thread_.join();
  for (auto& [fd, c] : clients_) {
    if (c->state == State::kOpen) {  // best effort, non-blocking
      const std::string f =
          EncodeFrame(WsOpcode::kClose, ClosePayload(kCloseGoingAway, "server stops"));
      [[maybe_unused]] ssize_t n = send(fd, f.data(), f.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    }
    close(fd);
  }
  close(listen_fd_);
  close(wake_fd_);
}

void FoxgloveServer::Wake() {
  const uint64_t one = 1;
  [[maybe_unused]] ssize_t n = write(wake_fd_, &one, sizeof(one));
}

uint32_t FoxgloveServer::AddChannel(const FoxgloveChannel& channel) {
  TP_THROW_UNLESS(!channel.topic.empty(), "FoxgloveChannel.topic: empty");
  TP_THROW_UNLESS(!channel.encoding.empty(),
                  "FoxgloveChannel.encoding of '" << channel.topic << "': empty");
  std::lock_guard<std::mutex> lock(mutex_);
  const uint32_t id = next_channel_++;
  channels_[id].info = channel;
  const std::string adv = AdvertiseJsonLocked({id});
  for (auto& [fd, c] : clients_)
    if (c->state == State::kOpen) QueueControlLocked(c.get(), adv);
  Wake();
  return id;
}

void FoxgloveServer::RemoveChannel(uint32_t channel_id) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (channels_.erase(channel_id) == 0) return;
  Json j;
  j["op"] = "unadvertise";
  j["channelIds"] = Json::array({channel_id});
  const std::string frame = Text(j);
  for (auto& [fd, c] : clients_) {
    const auto s = c->by_channel.find(channel_id);
    if (s != c->by_channel.end()) {
      c->subscriptions.erase(s->second);
      c->by_channel.erase(s);
    }
    if (c->state == State::kOpen) QueueControlLocked(c.get(), frame);
  }
  Wake();
}

bool FoxgloveServer::HasSubscribers(uint32_t channel_id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [fd, c] : clients_)
    if (c->by_channel.count(channel_id)) return true;
  return false;
}

void FoxgloveServer::Publish(uint32_t channel_id, uint64_t log_time_ns, const void* data,
                             size_t size) {
  const auto* p = static_cast<const uint8_t*>(data);
  Publish(channel_id, log_time_ns, std::make_shared<const std::vector<uint8_t>>(p, p + size));
}

void FoxgloveServer::Publish(uint32_t channel_id, uint64_t log_time_ns,
                             std::shared_ptr<const std::vector<uint8_t>> payload) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++totals_.published;
  const auto ch = channels_.find(channel_id);
  if (ch == channels_.end()) return;
  if (ch->second.info.latched) {
    ch->second.last = payload;
    ch->second.last_time = log_time_ns;
  }
  bool wake = false;
  for (auto& [fd, c] : clients_) {
    const auto s = c->by_channel.find(channel_id);
    if (s == c->by_channel.end() || c->state != State::kOpen) continue;
    wake = wake || c->queue.empty();
    QueueDataLocked(c.get(), s->second, log_time_ns, payload);
  }
  if (wake) Wake();
}

void FoxgloveServer::SendStatus(int level, const std::string& message) {
  Json j;
  j["op"] = "status";
  j["level"] = level;
  j["message"] = message;
  const std::string frame = Text(j);
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& [fd, c] : clients_)
    if (c->state == State::kOpen) QueueControlLocked(c.get(), frame);
  Wake();
}

FoxgloveServerStats FoxgloveServer::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  FoxgloveServerStats s = totals_;
  s.clients.clear();
  for (const auto& [fd, c] : clients_) {
    if (c->state == State::kHandshake) continue;
    FoxgloveClientStats cs = c->st;
    cs.subscriptions = static_cast<int>(c->subscriptions.size());
    cs.queue_messages = 0;
    cs.queue_bytes = 0;
    for (const Frame& f : c->queue)
      if (f.data) {
        ++cs.queue_messages;
        cs.queue_bytes += f.size();
      }
    s.clients.push_back(cs);
  }
  return s;
}

void FoxgloveServer::QueueControlLocked(Client* c, const std::string& frame) {
  Frame f;
  f.head = frame;
  c->queue.push_back(std::move(f));
  ++c->control_pending;
}

void FoxgloveServer::QueueTextLocked(Client* c, const std::string& json) {
  QueueControlLocked(c, EncodeFrame(WsOpcode::kText, json));
}

void FoxgloveServer::QueueErrorLocked(Client* c, const std::string& message) {
  Json j;
  j["op"] = "status";
  j["level"] = 2;
  j["message"] = message;
  QueueTextLocked(c, DumpJson(j, -1));
  ++c->st.errors_sent;
  ++totals_.client_errors;
}

void FoxgloveServer::QueueDataLocked(Client* c, uint32_t subscription, uint64_t time,
                                     const std::shared_ptr<const std::vector<uint8_t>>& payload) {
  Frame f;
  f.data = true;
  f.body = payload;
  f.head = EncodeFrameHeader(WsOpcode::kBinary, 13 + payload->size());
  f.head += static_cast<char>(0x01);
  for (int i = 0; i < 4; ++i) f.head += static_cast<char>((subscription >> (8 * i)) & 0xFF);
  for (int i = 0; i < 8; ++i) f.head += static_cast<char>((time >> (8 * i)) & 0xFF);
  // Bound the data queue: drop the oldest data messages (control messages stay).
  size_t n = 0, bytes = 0;
  for (const Frame& q : c->queue)
    if (q.data) {
      ++n;
      bytes += q.size();
    }
  while (n > 0 &&
         (n + 1 > options_.max_queue_messages || bytes + f.size() > options_.max_queue_bytes)) {
    for (auto it = c->queue.begin(); it != c->queue.end(); ++it) {
      if (!it->data) continue;
      bytes -= it->size();
      --n;
      c->queue.erase(it);
      ++c->st.dropped;
      ++totals_.dropped;
      break;
    }
  }
  if (f.size() > options_.max_queue_bytes) {  // alone larger than the bound
    ++c->st.dropped;
    ++totals_.dropped;
    return;
  }
  c->queue.push_back(std::move(f));
  ++c->st.messages_queued;
}

std::string FoxgloveServer::AdvertiseJsonLocked(const std::vector<uint32_t>& ids) const {
  Json j;
  j["op"] = "advertise";
  j["channels"] = Json::array();
  for (uint32_t id : ids) {
    const auto it = channels_.find(id);
    if (it == channels_.end()) continue;
    const FoxgloveChannel& ch = it->second.info;
    Json c;
    c["id"] = id;
    c["topic"] = ch.topic;
    c["encoding"] = ch.encoding;
    c["schemaName"] = ch.schema_name;
    c["schema"] = ch.schema;
    if (!ch.schema_encoding.empty()) c["schemaEncoding"] = ch.schema_encoding;
    j["channels"].push_back(c);
  }
  return Text(j);
}

void FoxgloveServer::Run() {
  std::vector<pollfd> fds;
  std::vector<Client*> polled;
  while (!stop_) {
    fds.clear();
    polled.clear();
    fds.push_back({listen_fd_, POLLIN, 0});
    fds.push_back({wake_fd_, POLLIN, 0});
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (auto& [fd, c] : clients_) {
        short ev = POLLIN;
        if (c->has_current || !c->queue.empty()) ev |= POLLOUT;
        fds.push_back({fd, ev, 0});
        polled.push_back(c.get());
      }
    }
    const int r = poll(fds.data(), fds.size(), kPollTimeoutMs);
    if (r < 0 && errno != EINTR) break;
    if (fds[1].revents & POLLIN) {
      uint64_t v;
      [[maybe_unused]] ssize_t n = read(wake_fd_, &v, sizeof(v));
    }
    std::vector<int> dead;
    const double now = NowS();
    for (size_t i = 0; i < polled.size(); ++i) {
      Client* c = polled[i];
      const short re = fds[i + 2].revents;
      bool ok = true;
      if (re & (POLLIN | POLLHUP | POLLERR)) {
        Read(c);
        if (c->fd < 0) ok = false;
      }
      if (ok && (re & POLLOUT)) ok = Write(c);
      if (ok && c->state == State::kClosing) {
        bool flushed;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          flushed = !c->has_current && c->queue.empty();
        }
        if (c->closing_since == 0) c->closing_since = now;
        if (flushed && !c->shut_down) {  // everything sent: FIN, then wait for the peer's
          shutdown(c->fd, SHUT_WR);
          c->shut_down = true;
        }
        if (now - c->closing_since > options_.close_timeout_s) ok = false;
      }
      if (ok && c->state == State::kHandshake &&
          now - c->accepted_at > options_.handshake_timeout_s) {
        std::lock_guard<std::mutex> lock(mutex_);
        ++totals_.handshake_timeouts;
        ok = false;
      }
      if (!ok) dead.push_back(fds[i + 2].fd);  // c->fd is -1 when the peer went
    }
    for (int fd : dead) CloseClient(fd);
    if (fds[0].revents & POLLIN) Accept();
  }
}

void FoxgloveServer::CloseClient(int fd) {
  std::lock_guard<std::mutex> lock(mutex_);
  clients_.erase(fd);
  close(fd);
}

void FoxgloveServer::Accept() {
  for (;;) {
    sockaddr_in addr{};
    socklen_t len = sizeof(addr);
    const int fd =
        accept4(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;
    std::lock_guard<std::mutex> lock(mutex_);
    ++totals_.connections;
    if (static_cast<int>(clients_.size()) >= options_.max_clients) {
      ++totals_.refused;
      close(fd);
      continue;
    }
    const int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
    auto c = std::make_unique<Client>();
    c->fd = fd;
    c->st.id = next_client_++;
    c->accepted_at = NowS();
    char ip[INET_ADDRSTRLEN] = {};
    inet_ntop(AF_INET, &addr.sin_addr, ip, sizeof(ip));
    c->st.peer = std::string(ip) + ":" + std::to_string(ntohs(addr.sin_port));
    c->decoder = WsDecoder(options_.max_client_message_bytes);
    clients_[fd] = std::move(c);
  }
}

void FoxgloveServer::Read(Client* c) {
  char buf[64 << 10];
  for (;;) {
    const ssize_t n = recv(c->fd, buf, sizeof(buf), 0);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
      c->fd = -1;  // peer gone: closed by Run
      return;
    }
    if (n < 0) return;
    if (c->state == State::kClosing) continue;  // drained, so that close() sends no RST
    if (c->state == State::kHandshake) {
      c->request.append(buf, static_cast<size_t>(n));
      HandleHandshake(c);
      if (c->state != State::kOpen) return;
      continue;
    }
    if (c->state != State::kOpen) return;
    c->decoder.Feed(buf, static_cast<size_t>(n));
    WsMessage m;
    while (c->state == State::kOpen && c->decoder.Next(&m)) {
      if (m.opcode == WsOpcode::kText) {
        HandleText(c, m.payload);
        continue;
      }
      std::lock_guard<std::mutex> lock(mutex_);
      if (m.opcode == WsOpcode::kBinary) {
        char op[8];
        std::snprintf(op, sizeof(op), "0x%02x",
                      m.payload.empty() ? 0 : static_cast<uint8_t>(m.payload[0]));
        QueueErrorLocked(c, std::string("binary client message (opcode ") + op +
                                ") not supported: the server has no clientPublish capability");
      } else if (m.opcode == WsOpcode::kPing) {
        QueueControlLocked(c, EncodeFrame(WsOpcode::kPong, m.payload));
      } else if (m.opcode == WsOpcode::kClose) {
        QueueControlLocked(c, EncodeFrame(WsOpcode::kClose, ClosePayload(kCloseNormal, "")));
        c->state = State::kClosing;
      }
      if (c->control_pending > kMaxControlBacklog) {
        c->state = State::kClosing;  // a client that never reads its answers: cut at once
        c->closing_since = NowS() - options_.close_timeout_s;
      }
    }
    if (c->decoder.failed()) {
      std::lock_guard<std::mutex> lock(mutex_);
      QueueErrorLocked(c, "WebSocket protocol error: " + c->decoder.error() + "; closing");
      QueueControlLocked(c, EncodeFrame(WsOpcode::kClose,
                                        ClosePayload(c->decoder.error_code(), c->decoder.error())));
      c->state = State::kClosing;
      ++totals_.protocol_errors;
      return;
    }
  }
}

void FoxgloveServer::HandleHandshake(Client* c) {
  const size_t end = c->request.find("\r\n\r\n");
  std::string error, response;
  if (end == std::string::npos) {
    if (c->request.size() <= kMaxRequestBytes) return;
    error = "request head longer than " + std::to_string(kMaxRequestBytes) + " bytes";
  } else {
    HttpRequest req;
    if (ParseHttpRequest(c->request.substr(0, end), &req, &error))
      response = WebSocketHandshakeResponse(req, kFoxgloveSubprotocol, &error);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (response.empty()) {
    QueueControlLocked(
        c, HttpErrorResponse(400, "Bad Request",
                             "Foxglove WebSocket server (subprotocol " +
                                 std::string(kFoxgloveSubprotocol) + "): bad handshake: " + error));
    ++totals_.handshakes_rejected;
    c->state = State::kClosing;
    return;
  }
  QueueControlLocked(c, response);
  Json info;
  info["op"] = "serverInfo";
  info["name"] = options_.name;
  info["capabilities"] = Json::array();
  info["supportedEncodings"] = Json::array();
  info["metadata"] = Json::object();
  info["sessionId"] = session_id_;
  QueueControlLocked(c, Text(info));
  std::vector<uint32_t> ids;
  for (const auto& [id, ch] : channels_) ids.push_back(id);
  QueueControlLocked(c, AdvertiseJsonLocked(ids));
  c->state = State::kOpen;
  // Bytes after the head are the first frames.
  const std::string rest = c->request.substr(end + 4);
  c->request.clear();
  if (!rest.empty()) c->decoder.Feed(rest.data(), rest.size());
}

void FoxgloveServer::HandleText(Client* c, const std::string& text) {
  Json j;
  try {
    j = Json::parse(text);
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    QueueErrorLocked(c, "text message is not JSON: " + std::string(e.what()).substr(0, 200));
    return;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (!j.is_object() || !j.contains("op") || !j["op"].is_string()) {
    QueueErrorLocked(c, "text message is not a JSON object with a string field \"op\"");
    return;
  }
  const std::string op = j["op"];
  auto as_u32 = [](const Json& v, uint32_t* out) {
    if (!v.is_number_integer() && !v.is_number_unsigned()) return false;
    const int64_t x = v.get<int64_t>();
    if (x < 0 || x > 0xFFFFFFFFLL) return false;
    *out = static_cast<uint32_t>(x);
    return true;
  };
  if (op == "subscribe") {
    if (!j.contains("subscriptions") || !j["subscriptions"].is_array()) {
      QueueErrorLocked(c, "subscribe: \"subscriptions\" must be an array of {id, channelId}");
      return;
    }
    for (const Json& s : j["subscriptions"]) {
      uint32_t id = 0, channel = 0;
      if (!s.is_object() || !s.contains("id") || !s.contains("channelId") ||
          !as_u32(s["id"], &id) || !as_u32(s["channelId"], &channel)) {
        QueueErrorLocked(c, "subscribe: entry " + s.dump().substr(0, 100) +
                                " is not {id, channelId} with unsigned 32-bit integers");
        continue;
      }
      const auto ch = channels_.find(channel);
      if (ch == channels_.end()) {
        QueueErrorLocked(c, "subscribe: unknown channel id " + std::to_string(channel) +
                                " (subscription " + std::to_string(id) + ")");
        continue;
      }
      if (c->subscriptions.count(id)) {
        QueueErrorLocked(c,
                         "subscribe: subscription id " + std::to_string(id) + " is already in use");
        continue;
      }
      if (c->by_channel.count(channel)) {
        QueueErrorLocked(c, "subscribe: channel " + std::to_string(channel) +
                                " is already subscribed (subscription " +
                                std::to_string(c->by_channel[channel]) + ")");
        continue;
      }
      c->subscriptions[id] = channel;
      c->by_channel[channel] = id;
      if (ch->second.info.latched && ch->second.last)
        QueueDataLocked(c, id, ch->second.last_time, ch->second.last);
    }
  } else if (op == "unsubscribe") {
    if (!j.contains("subscriptionIds") || !j["subscriptionIds"].is_array()) {
      QueueErrorLocked(c, "unsubscribe: \"subscriptionIds\" must be an array of numbers");
      return;
    }
    for (const Json& v : j["subscriptionIds"]) {
      uint32_t id = 0;
      if (!as_u32(v, &id) || !c->subscriptions.count(id)) {
        QueueErrorLocked(c, "unsubscribe: unknown subscription id " + v.dump().substr(0, 40));
        continue;
      }
      const uint32_t channel = c->subscriptions[id];
      c->subscriptions.erase(id);
      c->by_channel.erase(channel);
      // Messages of that subscription still queued are not sent.
      for (auto it = c->queue.begin(); it != c->queue.end();) {
        if (it->data && it->head.size() >= 5) {
          const size_t at = it->head.size() - 12;  // u32 subscription id, then u64 time
          uint32_t sid = 0;
          for (int i = 0; i < 4; ++i)
            sid |= uint32_t{static_cast<uint8_t>(it->head[at + i])} << (8 * i);
          if (sid == id) {
            it = c->queue.erase(it);
            continue;
          }
        }
        ++it;
      }
    }
  } else {
    QueueErrorLocked(c, "op '" + op.substr(0, 60) +
                            "' not supported (this server's capabilities: none; it serves "
                            "subscribe and unsubscribe)");
  }
  Wake();
}

bool FoxgloveServer::Write(Client* c) {
  for (;;) {
    if (!c->has_current) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (c->queue.empty()) return true;
      c->current = std::move(c->queue.front());
      c->queue.pop_front();
      if (!c->current.data && c->control_pending > 0) --c->control_pending;
      c->has_current = true;
      c->current_offset = 0;
    }
    const Frame& f = c->current;
    iovec iov[2];
    int n_iov = 0;
    const size_t head = f.head.size();
    size_t off = c->current_offset;
    if (off < head) {
      iov[n_iov++] = {const_cast<char*>(f.head.data()) + off, head - off};
      off = 0;
    } else {
      off -= head;
    }
    if (f.body && off < f.body->size())
      iov[n_iov++] = {const_cast<uint8_t*>(f.body->data()) + off, f.body->size() - off};
    msghdr msg{};
    msg.msg_iov = iov;
    msg.msg_iovlen = static_cast<size_t>(n_iov);
    const ssize_t n = n_iov == 0 ? 0 : sendmsg(c->fd, &msg, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return true;
      return false;
    }
    c->current_offset += static_cast<size_t>(n);
    std::lock_guard<std::mutex> lock(mutex_);
    c->st.bytes_sent += n;
    if (c->current_offset >= f.size()) {
      if (f.data) ++c->st.messages_sent;
      c->has_current = false;
      c->current = Frame();
    } else {
      return true;  // the socket is full
    }
  }
}

}  // namespace tp::transport::foxglove
