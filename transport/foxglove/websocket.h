// The pieces of RFC 6455 (The WebSocket Protocol) that a server needs, written from the RFC and
// free of sockets so they can be tested on known bytes:
//   - SHA-1 (RFC 3174) and base64 (RFC 4648) for the opening handshake's Sec-WebSocket-Accept:
//     base64(SHA-1(Sec-WebSocket-Key + "258EAFA5-E914-47DA-95CA-C5AB0DC85B11")) (RFC 6455 4.2.2);
//   - the HTTP upgrade request's parsing and checks (RFC 6455 4.2.1);
//   - frame headers (RFC 6455 5.2): FIN, opcode, MASK, payload length in 7 bits, or 126 + 16 bits,
//     or 127 + 64 bits, big-endian; a client's frames are masked with a 4-byte key (5.3), a
//     server's never are;
//   - an incremental frame decoder for what a client sends: masked frames, control frames (close,
//     ping, pong: at most 125 bytes, never fragmented), fragmented data messages reassembled.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace tp::transport::foxglove {

// The 20-byte SHA-1 digest of `data`.
std::array<uint8_t, 20> Sha1(const void* data, size_t size);
inline std::array<uint8_t, 20> Sha1(const std::string& s) { return Sha1(s.data(), s.size()); }
// Standard base64 with '=' padding.
std::string Base64(const void* data, size_t size);
// Sec-WebSocket-Accept for a client's Sec-WebSocket-Key (RFC 6455 4.2.2, step 5.4).
std::string WebSocketAcceptKey(const std::string& client_key);

enum class WsOpcode : uint8_t {
  kContinuation = 0x0,
  kText = 0x1,
  kBinary = 0x2,
  kClose = 0x8,
  kPing = 0x9,
  kPong = 0xA,
};

// RFC 6455 7.4.1 status codes the server sends.
inline constexpr uint16_t kCloseNormal = 1000;
inline constexpr uint16_t kCloseGoingAway = 1001;
inline constexpr uint16_t kCloseProtocolError = 1002;
inline constexpr uint16_t kCloseTooBig = 1009;

// The header of one frame with FIN set: 2, 4 or 10 bytes, plus the 4-byte key when `mask` is
// given (a client's frame; servers pass nullptr).
std::string EncodeFrameHeader(WsOpcode opcode, uint64_t payload_size,
                              const uint8_t* mask = nullptr);
// A whole frame: header + payload (masked with `mask` when given).
std::string EncodeFrame(WsOpcode opcode, const std::string& payload, const uint8_t* mask = nullptr);
// The payload of a close frame: the status code big-endian, then the UTF-8 reason (cut to fit 125).
std::string ClosePayload(uint16_t code, const std::string& reason);

// One complete message (or control frame) that WsDecoder took from the stream.
struct WsMessage {
  WsOpcode opcode = WsOpcode::kText;  // kText, kBinary, kClose, kPing or kPong
  std::string payload;                // unmasked; a fragmented message reassembled
};

// Decodes a client's byte stream. Feed() what the socket gave, then Next() until it returns false.
// On a protocol violation Next() returns false and error() says what (the connection must then be
// closed with kCloseProtocolError, or kCloseTooBig for error_code() 1009).
class WsDecoder {
 public:
  // `max_message_bytes`: a larger frame or reassembled message is an error (1009).
  // `require_mask`: a client's frames must be masked (RFC 6455 5.1); tests of server frames pass
  // false.
  explicit WsDecoder(size_t max_message_bytes = 16 << 20, bool require_mask = true);
  void Feed(const void* data, size_t size);
  // Takes the next complete message into *out. False when more bytes are needed or on an error.
  bool Next(WsMessage* out);
  bool failed() const { return !error_.empty(); }
  const std::string& error() const { return error_; }
  uint16_t error_code() const { return error_code_; }
  size_t buffered() const { return buffer_.size() - pos_; }

 private:
  bool Fail(uint16_t code, const std::string& what);
  size_t max_message_bytes_;
  bool require_mask_;
  std::string buffer_;
  size_t pos_ = 0;
  std::string fragments_;  // a fragmented data message so far
  WsOpcode fragmented_opcode_ = WsOpcode::kText;
  bool in_fragmented_ = false;
  std::string error_;
  uint16_t error_code_ = 0;
};

// An HTTP request head ("GET /path HTTP/1.1" + headers, up to the blank line).
struct HttpRequest {
  std::string method, target, version;
  std::map<std::string, std::string> headers;  // names lower-cased; repeated ones joined by ", "
  // The header's value or "" (name lower-case).
  std::string Header(const std::string& name) const;
};

// Parses the head (without the final CRLF CRLF). Returns false with *error set when malformed.
bool ParseHttpRequest(const std::string& head, HttpRequest* out, std::string* error);

// Checks `request` as a WebSocket opening handshake (RFC 6455 4.2.1: GET, HTTP/1.1, Upgrade:
// websocket, Connection: upgrade, Sec-WebSocket-Version: 13, a 16-byte base64 Sec-WebSocket-Key)
// that offers `subprotocol` in Sec-WebSocket-Protocol. On success returns the 101 response;
// otherwise "" and *error says which header is at fault.
std::string WebSocketHandshakeResponse(const HttpRequest& request, const std::string& subprotocol,
                                       std::string* error);

// "HTTP/1.1 400 Bad Request" with a text body `message` and Connection: close.
std::string HttpErrorResponse(int status, const std::string& reason, const std::string& message);

}  // namespace tp::transport::foxglove
