// A minimal blocking WebSocket client for the tests (loopback only): the opening handshake, masked
// frames out, frames in through WsDecoder. Not part of the library.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <string>

#include "transport/foxglove/websocket.h"

namespace tp::transport::foxglove::testing {

class TestClient {
 public:
  // Connects to 127.0.0.1:port; `rcvbuf` > 0 shrinks the receive buffer (a slow client).
  explicit TestClient(int port, int rcvbuf = 0) : decoder_(64u << 20, /*require_mask=*/false) {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    if (rcvbuf > 0) setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf));
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    connected_ = connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
  }
  ~TestClient() {
    if (fd_ >= 0) close(fd_);
  }
  bool connected() const { return connected_; }
  int fd() const { return fd_; }

  bool SendRaw(const std::string& bytes) {
    size_t off = 0;
    while (off < bytes.size()) {
      const ssize_t n = send(fd_, bytes.data() + off, bytes.size() - off, MSG_NOSIGNAL);
      if (n <= 0) return false;
      off += static_cast<size_t>(n);
    }
    return true;
  }
  // Reads until `until` appears in what was read (or EOF / timeout); returns everything read.
  std::string ReadRaw(double timeout_s, const std::string& until = "") {
    std::string got;
    const auto end = Deadline(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      if (!until.empty() && got.find(until) != std::string::npos) break;
      char buf[4096];
      if (!WaitReadable(end)) break;
      const ssize_t n = recv(fd_, buf, sizeof(buf), 0);
      if (n <= 0) break;
      got.append(buf, static_cast<size_t>(n));
    }
    return got;
  }
  // The opening handshake offering `protocol`; returns the response head (and keeps any bytes
  // after it for the decoder).
  std::string Handshake(const std::string& protocol = "foxglove.websocket.v1") {
    SendRaw(
        "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
        "Sec-WebSocket-Protocol: " +
        protocol + "\r\n\r\n");
    const std::string got = ReadRaw(10.0, "\r\n\r\n");
    const size_t end = got.find("\r\n\r\n");
    if (end == std::string::npos) return got;
    decoder_.Feed(got.data() + end + 4, got.size() - end - 4);
    return got.substr(0, end);
  }
  bool SendText(const std::string& text) {
    const uint8_t mask[4] = {0x12, 0x34, 0x56, 0x78};
    return SendRaw(EncodeFrame(WsOpcode::kText, text, mask));
  }
  // The next frame from the server within timeout_s; false on timeout, EOF or a bad frame.
  bool Next(WsMessage* m, double timeout_s) {
    const auto end = Deadline(timeout_s);
    for (;;) {
      if (decoder_.Next(m)) return true;
      if (decoder_.failed() || !WaitReadable(end)) return false;
      char buf[64 << 10];
      const ssize_t n = recv(fd_, buf, sizeof(buf), 0);
      if (n <= 0) return false;
      decoder_.Feed(buf, static_cast<size_t>(n));
    }
  }

 private:
  static std::chrono::steady_clock::time_point Deadline(double s) {
    return std::chrono::steady_clock::now() +
           std::chrono::microseconds(static_cast<int64_t>(s * 1e6));
  }
  bool WaitReadable(std::chrono::steady_clock::time_point end) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          end - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) return false;
    pollfd p{fd_, POLLIN, 0};
    return poll(&p, 1, static_cast<int>(left)) > 0;
  }
  int fd_ = -1;
  bool connected_ = false;
  WsDecoder decoder_;
};

}  // namespace tp::transport::foxglove::testing
