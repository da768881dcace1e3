#include "transport/foxglove/websocket.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <sstream>

namespace tp::transport::foxglove {
namespace {

uint32_t Rotl(uint32_t x, int n) { return (x << n) | (x >> (32 - n)); }

void Sha1Block(const uint8_t* block, uint32_t h[5]) {
  uint32_t w[80];
  for (int t = 0; t < 16; ++t)
    w[t] = (uint32_t{block[4 * t]} << 24) | (uint32_t{block[4 * t + 1]} << 16) |
           (uint32_t{block[4 * t + 2]} << 8) | uint32_t{block[4 * t + 3]};
  for (int t = 16; t < 80; ++t) w[t] = Rotl(w[t - 3] ^ w[t - 8] ^ w[t - 14] ^ w[t - 16], 1);
  uint32_t a = h[0], b = h[1], c = h[2], d = h[3], e = h[4];
  for (int t = 0; t < 80; ++t) {
    uint32_t f, k;
    if (t < 20) {
      f = (b & c) | (~b & d);
      k = 0x5A827999;
    } else if (t < 40) {
      f = b ^ c ^ d;
      k = 0x6ED9EBA1;
    } else if (t < 60) {
      f = (b & c) | (b & d) | (c & d);
      k = 0x8F1BBCDC;
    } else {
      f = b ^ c ^ d;
      k = 0xCA62C1D6;
    }
    const uint32_t temp = Rotl(a, 5) + f + e + w[t] + k;
    e = d;
    d = c;
    c = Rotl(b, 30);
    b = a;
    a = temp;
  }
  h[0] += a;
  h[1] += b;
  h[2] += c;
  h[3] += d;
  h[4] += e;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string Trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
  return s.substr(b, e - b);
}

// True when the comma-separated header value has `token` (case-insensitive).
bool HasToken(const std::string& value, const std::string& token) {
  std::stringstream ss(value);
  std::string item;
  while (std::getline(ss, item, ','))
    if (Lower(Trim(item)) == Lower(token)) return true;
  return false;
}

int Base64Value(char c) {
  if (c >= 'A' && c <= 'Z') return c - 'A';
  if (c >= 'a' && c <= 'z') return c - 'a' + 26;
  if (c >= '0' && c <= '9') return c - '0' + 52;
  if (c == '+') return 62;
  if (c == '/') return 63;
  return -1;
}

// Length in bytes of what a base64 text decodes to, or -1 when it is not base64.
int Base64DecodedSize(const std::string& s) {
  if (s.empty() || s.size() % 4 != 0) return -1;
  size_t pad = 0;
  while (pad < 2 && s[s.size() - 1 - pad] == '=') ++pad;
  for (size_t i = 0; i + pad < s.size(); ++i)
    if (Base64Value(s[i]) < 0) return -1;
  return static_cast<int>(s.size() / 4 * 3 - pad);
}

}  // namespace

std::array<uint8_t, 20> Sha1(const void* data, size_t size) {
  uint32_t h[5] = {0x67452301, 0xEFCDAB89, 0x98BADCFE, 0x10325476, 0xC3D2E1F0};
  const auto* p = static_cast<const uint8_t*>(data);
  size_t full = size / 64;
  for (size_t i = 0; i < full; ++i) Sha1Block(p + 64 * i, h);
  // Padding: 0x80, zeros, the message length in bits as a big-endian u64 (RFC 3174 4).
  uint8_t tail[128] = {};
  const size_t rest = size - 64 * full;
  if (rest > 0) std::memcpy(tail, p + 64 * full, rest);
  tail[rest] = 0x80;
  const size_t tail_size = rest + 1 + 8 <= 64 ? 64 : 128;
  const uint64_t bits = static_cast<uint64_t>(size) * 8;
  for (int i = 0; i < 8; ++i) tail[tail_size - 1 - i] = static_cast<uint8_t>(bits >> (8 * i));
  Sha1Block(tail, h);
  if (tail_size == 128) Sha1Block(tail + 64, h);
  std::array<uint8_t, 20> out{};
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j) out[4 * i + j] = static_cast<uint8_t>(h[i] >> (24 - 8 * j));
  return out;
}

std::string Base64(const void* data, size_t size) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* p = static_cast<const uint8_t*>(data);
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  for (size_t i = 0; i < size; i += 3) {
    const uint32_t n = (uint32_t{p[i]} << 16) | (i + 1 < size ? uint32_t{p[i + 1]} << 8 : 0) |
                       (i + 2 < size ? uint32_t{p[i + 2]} : 0);
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += i + 1 < size ? kAlphabet[(n >> 6) & 63] : '=';
    out += i + 2 < size ? kAlphabet[n & 63] : '=';
  }
  return out;
}

std::string WebSocketAcceptKey(const std::string& client_key) {
  const auto digest = Sha1(client_key + "258EAFA5-E914-47DA-95CA-C5AB0DC85B11");
  return Base64(digest.data(), digest.size());
}

std::string EncodeFrameHeader(WsOpcode opcode, uint64_t payload_size, const uint8_t* mask) {
  std::string h;
  h += static_cast<char>(0x80 | static_cast<uint8_t>(opcode));
  const uint8_t mask_bit = mask != nullptr ? 0x80 : 0;
  if (payload_size < 126) {
    h += static_cast<char>(mask_bit | payload_size);
  } else if (payload_size <= 0xFFFF) {
    h += static_cast<char>(mask_bit | 126);
    h += static_cast<char>(payload_size >> 8);
    h += static_cast<char>(payload_size & 0xFF);
  } else {
    h += static_cast<char>(mask_bit | 127);
    for (int i = 7; i >= 0; --i) h += static_cast<char>((payload_size >> (8 * i)) & 0xFF);
  }
  if (mask != nullptr) h.append(reinterpret_cast<const char*>(mask), 4);
  return h;
}

std::string EncodeFrame(WsOpcode opcode, const std::string& payload, const uint8_t* mask) {
  std::string f = EncodeFrameHeader(opcode, payload.size(), mask);
  const size_t start = f.size();
  f += payload;
  if (mask != nullptr)
    for (size_t i = 0; i < payload.size(); ++i)
      f[start + i] = static_cast<char>(f[start + i] ^ mask[i % 4]);
  return f;
}

std::string ClosePayload(uint16_t code, const std::string& reason) {
  std::string p;
  p += static_cast<char>(code >> 8);
  p += static_cast<char>(code & 0xFF);
  p += reason.substr(0, 123);
  return p;
}

WsDecoder::WsDecoder(size_t max_message_bytes, bool require_mask)
    : max_message_bytes_(max_message_bytes), require_mask_(require_mask) {}

void WsDecoder::Feed(const void* data, size_t size) {
  if (pos_ > 0 && pos_ == buffer_.size()) {
    buffer_.clear();
    pos_ = 0;
  } else if (pos_ > (1 << 16)) {
    buffer_.erase(0, pos_);
    pos_ = 0;
  }
  buffer_.append(static_cast<const char*>(data), size);
}

bool WsDecoder::Fail(uint16_t code, const std::string& what) {
  error_ = what;
  error_code_ = code;
  return false;
}

bool WsDecoder::Next(WsMessage* out) {
  while (!failed()) {
    const size_t avail = buffer_.size() - pos_;
    if (avail < 2) return false;
    const auto* p = reinterpret_cast<const uint8_t*>(buffer_.data() + pos_);
    const bool fin = (p[0] & 0x80) != 0;
    if ((p[0] & 0x70) != 0)
      return Fail(kCloseProtocolError, "reserved bits RSV1-3 set (no extension was negotiated)");
    const uint8_t op = p[0] & 0x0F;
    const bool masked = (p[1] & 0x80) != 0;
    uint64_t len = p[1] & 0x7F;
    size_t header = 2;
    if (len == 126) {
      if (avail < 4) return false;
      len = (uint64_t{p[2]} << 8) | p[3];
      header = 4;
    } else if (len == 127) {
      if (avail < 10) return false;
      len = 0;
      for (int i = 0; i < 8; ++i) len = (len << 8) | p[2 + i];
      if (len >> 63) return Fail(kCloseProtocolError, "64-bit payload length with the top bit set");
      header = 10;
    }
    const bool control = (op & 0x8) != 0;
    if (op != 0x0 && op != 0x1 && op != 0x2 && op != 0x8 && op != 0x9 && op != 0xA) {
      std::ostringstream m;
      m << "unknown opcode 0x" << std::hex << int{op};
      return Fail(kCloseProtocolError, m.str());
    }
    if (control && (!fin || len > 125))
      return Fail(kCloseProtocolError, "control frame fragmented or longer than 125 bytes");
    if (require_mask_ && !masked) return Fail(kCloseProtocolError, "client frame is not masked");
    if (len > max_message_bytes_ || (!control && fragments_.size() + len > max_message_bytes_))
      return Fail(kCloseTooBig,
                  "message of more than " + std::to_string(max_message_bytes_) + " bytes");
    if (masked) header += 4;
    if (avail < header + len) return false;
    const uint8_t* key = masked ? p + header - 4 : nullptr;
    std::string payload(reinterpret_cast<const char*>(p + header), static_cast<size_t>(len));
    if (key != nullptr)
      for (size_t i = 0; i < payload.size(); ++i)
        payload[i] = static_cast<char>(payload[i] ^ key[i % 4]);
    pos_ += header + static_cast<size_t>(len);

    if (control) {
      out->opcode = static_cast<WsOpcode>(op);
      out->payload = std::move(payload);
      return true;
    }
    if (op == 0x0) {
      if (!in_fragmented_) return Fail(kCloseProtocolError, "continuation frame with no message");
      fragments_ += payload;
      if (!fin) continue;
      out->opcode = fragmented_opcode_;
      out->payload = std::move(fragments_);
      fragments_.clear();
      in_fragmented_ = false;
      return true;
    }
    if (in_fragmented_)
      return Fail(kCloseProtocolError, "new data frame inside a fragmented message");
    if (!fin) {
      in_fragmented_ = true;
      fragmented_opcode_ = static_cast<WsOpcode>(op);
      fragments_ = std::move(payload);
      continue;
    }
    out->opcode = static_cast<WsOpcode>(op);
    out->payload = std::move(payload);
    return true;
  }
  return false;
}

std::string HttpRequest::Header(const std::string& name) const {
  const auto it = headers.find(name);
  return it == headers.end() ? "" : it->second;
}

bool ParseHttpRequest(const std::string& head, HttpRequest* out, std::string* error) {
  *out = HttpRequest();
  std::istringstream in(head);
  std::string line;
  if (!std::getline(in, line)) {
    *error = "empty request";
    return false;
  }
  line = Trim(line);
  std::istringstream rl(line);
  if (!(rl >> out->method >> out->target >> out->version) || out->version.rfind("HTTP/", 0) != 0) {
    *error = "malformed request line '" + line.substr(0, 80) + "'";
    return false;
  }
  while (std::getline(in, line)) {
    line = Trim(line);
    if (line.empty()) continue;
    const size_t colon = line.find(':');
    if (colon == std::string::npos || colon == 0) {
      *error = "malformed header line '" + line.substr(0, 80) + "'";
      return false;
    }
    const std::string name = Lower(Trim(line.substr(0, colon)));
    const std::string value = Trim(line.substr(colon + 1));
    auto& v = out->headers[name];
    v = v.empty() ? value : v + ", " + value;
  }
  return true;
}

std::string WebSocketHandshakeResponse(const HttpRequest& r, const std::string& subprotocol,
                                       std::string* error) {
  if (r.method != "GET") {
    *error = "method " + r.method + " (a WebSocket handshake is a GET)";
    return "";
  }
  if (r.version != "HTTP/1.1") {
    *error = "version " + r.version + " (a WebSocket handshake needs HTTP/1.1)";
    return "";
  }
  if (!HasToken(r.Header("upgrade"), "websocket")) {
    *error = "no 'Upgrade: websocket' header (not a WebSocket request)";
    return "";
  }
  if (!HasToken(r.Header("connection"), "upgrade")) {
    *error = "no 'Connection: Upgrade' header";
    return "";
  }
  if (r.Header("sec-websocket-version") != "13") {
    *error = "Sec-WebSocket-Version '" + r.Header("sec-websocket-version") + "' (must be 13)";
    return "";
  }
  const std::string key = r.Header("sec-websocket-key");
  if (Base64DecodedSize(key) != 16) {
    *error = "Sec-WebSocket-Key '" + key.substr(0, 40) + "' is not 16 bytes in base64";
    return "";
  }
  if (!HasToken(r.Header("sec-websocket-protocol"), subprotocol)) {
    *error = "Sec-WebSocket-Protocol '" + r.Header("sec-websocket-protocol") + "' does not offer " +
             subprotocol;
    return "";
  }
  return "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
         "Sec-WebSocket-Accept: " +
         WebSocketAcceptKey(key) + "\r\nSec-WebSocket-Protocol: " + subprotocol + "\r\n\r\n";
}

std::string HttpErrorResponse(int status, const std::string& reason, const std::string& message) {
  const std::string body = message + "\n";
  return "HTTP/1.1 " + std::to_string(status) + " " + reason +
         "\r\nContent-Type: text/plain; charset=utf-8\r\nContent-Length: " +
         std::to_string(body.size()) + "\r\nConnection: close\r\n\r\n" + body;
}

}  // namespace tp::transport::foxglove
