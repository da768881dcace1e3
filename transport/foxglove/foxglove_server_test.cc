// RFC 6455 pieces on known bytes, and the Foxglove WebSocket server (issue 18 part 5) on loopback
// through a raw test client: handshake, serverInfo/advertise, subscribe, Message Data bytes,
// unsubscribe, latched channels, unadvertise, status, and every bad-input path (non-WebSocket HTTP,
// a missing subprotocol, garbage frames, unknown ids, bad JSON, a client that stops reading).
#include "transport/foxglove/foxglove_server.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <thread>

#include "core/check.h"
#include "core/json.h"
#include "core/test_support.h"
#include "transport/foxglove/foxglove_test_client.h"
#include "transport/foxglove/websocket.h"

namespace tp::transport::foxglove {
namespace {

using testing::TestClient;

constexpr double kFunctionalTimeoutS = 10.0;  // generous: shared, loaded machines
constexpr double kQuietS = 0.3;               // "nothing more arrives" window

std::string Hex(const void* data, size_t n) {
  static const char* d = "0123456789abcdef";
  std::string s;
  const auto* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < n; ++i) {
    s += d[p[i] >> 4];
    s += d[p[i] & 15];
  }
  return s;
}
std::string Hex(const std::string& s) { return Hex(s.data(), s.size()); }

std::string Bytes(std::initializer_list<int> b) {
  std::string s;
  for (int x : b) s += static_cast<char>(x);
  return s;
}

// --- SHA-1, base64, the accept key ---

TEST(Sha1, Rfc3174AndFips180Vectors) {
  EXPECT_EQ(Hex(Sha1("abc").data(), 20), "a9993e364706816aba3e25717850c26c9cd0d89d");
  EXPECT_EQ(Hex(Sha1("").data(), 20), "da39a3ee5e6b4b0d3255bfef95601890afd80709");
  EXPECT_EQ(Hex(Sha1("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq").data(), 20),
            "84983e441c3bd26ebaae4aa1f95129e5e54670f1");
  EXPECT_EQ(Hex(Sha1(std::string(1000000, 'a')).data(), 20),
            "34aa973cd4c4daa4f61eeb2bdbad27316534016f");
}

TEST(Sha1, PaddingBoundaries) {
  // Lengths around the 55/56-byte and 64-byte block boundaries; digests from Python's hashlib.
  const std::pair<int, const char*> want[] = {{55, "c1c8bbdc22796e28c0e15163d20899b65621d65a"},
                                              {56, "c2db330f6083854c99d4b5bfb6e8f29f201be699"},
                                              {63, "03f09f5b158a7a8cdad920bddc29b81c18a551f5"},
                                              {64, "0098ba824b5c16427bd7a1122a5a442a25ec644d"},
                                              {65, "11655326c708d70319be2610e8a57d9a5b959d3b"},
                                              {119, "ee971065aaa017e0632a8ca6c77bb3bf8b1dfc56"},
                                              {120, "f34c1488385346a55709ba056ddd08280dd4c6d6"}};
  for (const auto& [n, hex] : want)
    EXPECT_EQ(Hex(Sha1(std::string(n, 'a')).data(), 20), hex) << n << " bytes";
}

TEST(Base64, Rfc4648Vectors) {
  const std::pair<const char*, const char*> v[] = {{"", ""},
                                                   {"f", "Zg=="},
                                                   {"fo", "Zm8="},
                                                   {"foo", "Zm9v"},
                                                   {"foob", "Zm9vYg=="},
                                                   {"fooba", "Zm9vYmE="},
                                                   {"foobar", "Zm9vYmFy"}};
  for (const auto& [in, out] : v) EXPECT_EQ(Base64(in, std::strlen(in)), out) << in;
}

TEST(Handshake, AcceptKeyOfRfc6455Example) {
  // RFC 6455 section 1.3: key "dGhlIHNhbXBsZSBub25jZQ==" -> "s3pPLMBiTxaQ9kYGzzhZRbK+xOo=".
  EXPECT_EQ(WebSocketAcceptKey("dGhlIHNhbXBsZSBub25jZQ=="), "s3pPLMBiTxaQ9kYGzzhZRbK+xOo=");
}

TEST(Handshake, ResponseToRfc6455ExampleRequest) {
  HttpRequest r;
  std::string error;
  ASSERT_TRUE(ParseHttpRequest(
      "GET /chat HTTP/1.1\r\nHost: server.example.com\r\nUpgrade: websocket\r\n"
      "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
      "Origin: http://example.com\r\nSec-WebSocket-Protocol: chat, foxglove.websocket.v1\r\n"
      "Sec-WebSocket-Version: 13",
      &r, &error))
      << error;
  EXPECT_EQ(r.target, "/chat");
  EXPECT_EQ(r.Header("host"), "server.example.com");
  const std::string resp = WebSocketHandshakeResponse(r, kFoxgloveSubprotocol, &error);
  EXPECT_EQ(resp,
            "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            "Sec-WebSocket-Accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo=\r\n"
            "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n");
}

TEST(Handshake, EachBadHeaderIsNamed) {
  const std::string good =
      "GET / HTTP/1.1\r\nUpgrade: websocket\r\nConnection: keep-alive, Upgrade\r\n"
      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
      "Sec-WebSocket-Protocol: foxglove.websocket.v1";
  auto check = [](const std::string& head, const std::string& want_in_error) {
    HttpRequest r;
    std::string error;
    if (ParseHttpRequest(head, &r, &error)) {
      EXPECT_EQ(WebSocketHandshakeResponse(r, kFoxgloveSubprotocol, &error), "");
    }
    EXPECT_NE(error.find(want_in_error), std::string::npos) << error;
  };
  HttpRequest ok;
  std::string error;
  ASSERT_TRUE(ParseHttpRequest(good, &ok, &error));
  EXPECT_NE(WebSocketHandshakeResponse(ok, kFoxgloveSubprotocol, &error), "") << error;
  auto without = [&](const std::string& header) {
    std::string h = good;
    const size_t at = h.find(header);
    const size_t end = h.find("\r\n", at);
    h.erase(at, end == std::string::npos ? std::string::npos : end - at + 2);
    return h;
  };
  check(without("Upgrade: websocket"), "Upgrade: websocket");
  check(without("Sec-WebSocket-Version"), "Sec-WebSocket-Version");
  check(without("Sec-WebSocket-Key"), "Sec-WebSocket-Key");
  check(without("Sec-WebSocket-Protocol"), "does not offer foxglove.websocket.v1");
  check("POST / HTTP/1.1\r\nUpgrade: websocket", "method POST");
  check("garbage", "malformed request line");
  check("GET / HTTP/1.1\r\nno colon here", "malformed header line");
}

// --- frames (RFC 6455 5.7 examples) ---

TEST(Frames, EncodeRfc6455Examples) {
  EXPECT_EQ(Hex(EncodeFrame(WsOpcode::kText, "Hello")), "810548656c6c6f");
  const uint8_t mask[4] = {0x37, 0xfa, 0x21, 0x3d};
  EXPECT_EQ(Hex(EncodeFrame(WsOpcode::kText, "Hello", mask)), "818537fa213d7f9f4d5158");
  EXPECT_EQ(Hex(EncodeFrame(WsOpcode::kPing, "Hello")), "890548656c6c6f");
  EXPECT_EQ(Hex(EncodeFrame(WsOpcode::kPong, "Hello", mask)), "8a8537fa213d7f9f4d5158");
  // 256 bytes: 126 + 16-bit length; 65536 bytes: 127 + 64-bit length.
  EXPECT_EQ(Hex(EncodeFrameHeader(WsOpcode::kBinary, 256)), "827e0100");
  EXPECT_EQ(Hex(EncodeFrameHeader(WsOpcode::kBinary, 65536)), "827f0000000000010000");
  EXPECT_EQ(Hex(EncodeFrameHeader(WsOpcode::kBinary, 125)), "827d");
  EXPECT_EQ(Hex(EncodeFrameHeader(WsOpcode::kBinary, 126)), "827e007e");
  EXPECT_EQ(Hex(EncodeFrameHeader(WsOpcode::kBinary, 65535)), "827effff");
  EXPECT_EQ(Hex(ClosePayload(1002, "x")), "03ea78");
}

TEST(Frames, DecodeMaskedClientFrames) {
  WsDecoder d;
  WsMessage m;
  d.Feed(Bytes({0x81, 0x85, 0x37, 0xfa, 0x21, 0x3d, 0x7f, 0x9f, 0x4d, 0x51, 0x58}).data(), 11);
  ASSERT_TRUE(d.Next(&m)) << d.error();
  EXPECT_EQ(m.opcode, WsOpcode::kText);
  EXPECT_EQ(m.payload, "Hello");
  EXPECT_FALSE(d.Next(&m));
  EXPECT_FALSE(d.failed());
}

TEST(Frames, DecodeSixteenAndSixtyFourBitLengthsByteByByte) {
  const uint8_t mask[4] = {0xa1, 0x02, 0xb3, 0x04};
  for (size_t n : {size_t{126}, size_t{300}, size_t{65535}, size_t{65536}, size_t{70000}}) {
    std::string payload(n, '\0');
    for (size_t i = 0; i < n; ++i) payload[i] = static_cast<char>((i * 7 + 3) & 0xFF);
    const std::string frame = EncodeFrame(WsOpcode::kBinary, payload, mask);
    // Header bytes by hand: FIN|binary, MASK|126 or 127, the big-endian length, the key.
    const std::string want_head =
        n <= 65535 ? Bytes({0x82, 0xfe, static_cast<int>(n >> 8), static_cast<int>(n & 0xFF)})
                   : Bytes({0x82, 0xff, 0, 0, 0, 0, 0, static_cast<int>(n >> 16),
                            static_cast<int>((n >> 8) & 0xFF), static_cast<int>(n & 0xFF)});
    EXPECT_EQ(Hex(frame.substr(0, want_head.size())), Hex(want_head)) << n;
    EXPECT_EQ(static_cast<uint8_t>(frame[want_head.size() + 4]),
              static_cast<uint8_t>(payload[0]) ^ mask[0]);
    WsDecoder d;
    WsMessage m;
    bool got = false;
    for (size_t i = 0; i < frame.size(); i += 997) {  // in pieces that split the header
      d.Feed(frame.data() + i, std::min<size_t>(997, frame.size() - i));
      if (d.Next(&m)) {
        got = true;
        EXPECT_EQ(i + 997 >= frame.size(), true) << "message before its last byte";
      }
    }
    ASSERT_TRUE(got) << n << ": " << d.error();
    EXPECT_EQ(m.opcode, WsOpcode::kBinary);
    EXPECT_EQ(m.payload, payload) << n;
  }
}

TEST(Frames, FragmentedMessageWithInterleavedPing) {
  const uint8_t mask[4] = {1, 2, 3, 4};
  std::string hel = EncodeFrame(WsOpcode::kText, "Hel", mask);
  hel[0] = static_cast<char>(0x01);  // FIN clear: first fragment
  std::string lo = EncodeFrame(WsOpcode::kContinuation, "lo", mask);
  const std::string ping = EncodeFrame(WsOpcode::kPing, "p", mask);
  const std::string all = hel + ping + lo;
  WsDecoder d;
  d.Feed(all.data(), all.size());
  WsMessage m;
  ASSERT_TRUE(d.Next(&m)) << d.error();
  EXPECT_EQ(m.opcode, WsOpcode::kPing);
  EXPECT_EQ(m.payload, "p");
  ASSERT_TRUE(d.Next(&m)) << d.error();
  EXPECT_EQ(m.opcode, WsOpcode::kText);
  EXPECT_EQ(m.payload, "Hello");
}

TEST(Frames, ProtocolViolationsAreNamed) {
  const uint8_t mask[4] = {1, 2, 3, 4};
  auto error_of = [](const std::string& bytes, size_t max = 1 << 20) {
    WsDecoder d(max);
    d.Feed(bytes.data(), bytes.size());
    WsMessage m;
    EXPECT_FALSE(d.Next(&m));
    return std::make_pair(d.error(), d.error_code());
  };
  EXPECT_EQ(error_of(EncodeFrame(WsOpcode::kText, "x")).first, "client frame is not masked");
  std::string rsv = EncodeFrame(WsOpcode::kText, "x", mask);
  rsv[0] = static_cast<char>(rsv[0] | 0x40);
  EXPECT_NE(error_of(rsv).first.find("reserved bits"), std::string::npos);
  std::string op3 = EncodeFrame(WsOpcode::kText, "x", mask);
  op3[0] = static_cast<char>(0x83);
  EXPECT_EQ(error_of(op3).first, "unknown opcode 0x3");
  EXPECT_NE(error_of(EncodeFrame(WsOpcode::kPing, std::string(126, 'p'), mask))
                .first.find("control frame"),
            std::string::npos);
  EXPECT_EQ(error_of(EncodeFrame(WsOpcode::kContinuation, "x", mask)).first,
            "continuation frame with no message");
  const auto big = error_of(EncodeFrame(WsOpcode::kBinary, std::string(2000, 'b'), mask), 1024);
  EXPECT_EQ(big.second, kCloseTooBig);
  EXPECT_EQ(error_of(EncodeFrame(WsOpcode::kText, "x")).second, kCloseProtocolError);
}

// --- the server on loopback ---

FoxgloveServerOptions TestOptions() {
  FoxgloveServerOptions o;
  o.port = 0;  // any free port: tests run in parallel
  o.name = "foxglove_server_test";
  return o;
}

FoxgloveChannel TestChannel(const std::string& topic, bool latched = false) {
  FoxgloveChannel c;
  c.topic = topic;
  c.encoding = "cdr";
  c.schema_name = "std_msgs/msg/Empty";
  c.schema = "";
  c.latched = latched;
  return c;
}

// Reads text frames until one whose "op" is `op`; returns it (null on timeout).
Json NextOp(TestClient& c, const std::string& op, double timeout_s = kFunctionalTimeoutS) {
  WsMessage m;
  while (c.Next(&m, timeout_s)) {
    if (m.opcode != WsOpcode::kText) continue;
    Json j = Json::parse(m.payload);
    if (j.value("op", "") == op) return j;
  }
  return Json();
}

struct DataMessage {
  uint32_t subscription = 0;
  uint64_t time = 0;
  std::string payload;
};

bool ParseData(const WsMessage& m, DataMessage* out) {
  if (m.opcode != WsOpcode::kBinary || m.payload.size() < 13 || m.payload[0] != 0x01) return false;
  const auto* p = reinterpret_cast<const uint8_t*>(m.payload.data());
  out->subscription = 0;
  out->time = 0;
  for (int i = 0; i < 4; ++i) out->subscription |= uint32_t{p[1 + i]} << (8 * i);
  for (int i = 0; i < 8; ++i) out->time |= uint64_t{p[5 + i]} << (8 * i);
  out->payload = m.payload.substr(13);
  return true;
}

// Next binary Message Data (text frames in between are skipped).
bool NextData(TestClient& c, DataMessage* d, double timeout_s = kFunctionalTimeoutS) {
  WsMessage m;
  while (c.Next(&m, timeout_s))
    if (ParseData(m, d)) return true;
  return false;
}

// Connects, checks the handshake, serverInfo and the first advertise; returns the advertise.
Json Open(TestClient& c) {
  EXPECT_TRUE(c.connected());
  const std::string head = c.Handshake();
  EXPECT_NE(head.find("HTTP/1.1 101"), std::string::npos) << head;
  EXPECT_NE(head.find("Sec-WebSocket-Accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo="), std::string::npos);
  EXPECT_NE(head.find("Sec-WebSocket-Protocol: foxglove.websocket.v1"), std::string::npos);
  const Json info = NextOp(c, "serverInfo");
  EXPECT_EQ(info.value("name", ""), "foxglove_server_test") << info.dump();
  EXPECT_TRUE(info.contains("capabilities") && info["capabilities"].is_array());
  EXPECT_TRUE(info.contains("supportedEncodings") && info["supportedEncodings"].is_array());
  return NextOp(c, "advertise");
}

// Waits until the server reports `n` open clients with `subs` subscriptions in total.
bool WaitForSubscriptions(const FoxgloveServer& s, int subs) {
  for (int i = 0; i < 1000; ++i) {
    int total = 0;
    for (const auto& c : s.stats().clients) total += c.subscriptions;
    if (total == subs) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

TEST(FoxgloveServer, AdvertiseSubscribeMessageDataUnsubscribe) {
  FoxgloveServer server(TestOptions());
  const uint32_t a = server.AddChannel(TestChannel("/a"));
  const uint32_t b = server.AddChannel(TestChannel("/b"));
  TestClient c1(server.port()), c2(server.port());
  const Json adv = Open(c1);
  ASSERT_EQ(adv["channels"].size(), 2u) << adv.dump();
  EXPECT_EQ(adv["channels"][0]["id"], a);
  EXPECT_EQ(adv["channels"][0]["topic"], "/a");
  EXPECT_EQ(adv["channels"][0]["encoding"], "cdr");
  EXPECT_EQ(adv["channels"][0]["schemaName"], "std_msgs/msg/Empty");
  EXPECT_EQ(adv["channels"][0]["schemaEncoding"], "ros2msg");
  Open(c2);
  c1.SendText(R"({"op":"subscribe","subscriptions":[{"id":7,"channelId":)" + std::to_string(a) +
              R"(},{"id":9,"channelId":)" + std::to_string(b) + "}]}");
  c2.SendText(R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":)" + std::to_string(b) +
              "}]}");
  ASSERT_TRUE(WaitForSubscriptions(server, 3));
  EXPECT_TRUE(server.HasSubscribers(a));
  server.Publish(a, 0x0102030405060708ULL, "AAA", 3);
  server.Publish(b, 42, "bb", 2);
  DataMessage d;
  ASSERT_TRUE(NextData(c1, &d));
  EXPECT_EQ(d.subscription, 7u);
  EXPECT_EQ(d.time, 0x0102030405060708ULL);
  EXPECT_EQ(d.payload, "AAA");
  ASSERT_TRUE(NextData(c1, &d));
  EXPECT_EQ(d.subscription, 9u);
  EXPECT_EQ(d.time, 42u);
  EXPECT_EQ(d.payload, "bb");
  ASSERT_TRUE(NextData(c2, &d));  // c2 is on /b only
  EXPECT_EQ(d.subscription, 0u);
  EXPECT_EQ(d.payload, "bb");

  // The raw bytes of one Message Data frame: FIN|binary, length 13+3, 0x01, u32 id, u64 time.
  server.Publish(a, 0x1122334455667788ULL, "xyz", 3);
  WsMessage raw;
  ASSERT_TRUE(c1.Next(&raw, kFunctionalTimeoutS));
  EXPECT_EQ(Hex(EncodeFrameHeader(raw.opcode, raw.payload.size()) + raw.payload),
            "8210"
            "01"
            "07000000"
            "8877665544332211"
            "78797a");

  c1.SendText(R"({"op":"unsubscribe","subscriptionIds":[7]})");
  ASSERT_TRUE(WaitForSubscriptions(server, 2));
  server.Publish(a, 1, "gone", 4);
  server.Publish(b, 2, "kept", 4);
  ASSERT_TRUE(NextData(c1, &d));
  EXPECT_EQ(d.subscription, 9u);  // nothing more on the unsubscribed channel
  EXPECT_EQ(d.payload, "kept");
  EXPECT_FALSE(NextData(c1, &d, kQuietS));
  EXPECT_EQ(server.stats().clients.size(), 2u);
}

TEST(FoxgloveServer, LateChannelsUnadvertiseLatchedAndStatus) {
  FoxgloveServer server(TestOptions());
  TestClient c(server.port());
  EXPECT_EQ(Open(c)["channels"].size(), 0u);
  const uint32_t tf = server.AddChannel(TestChannel("/tf_static", /*latched=*/true));
  const Json adv = NextOp(c, "advertise");
  ASSERT_EQ(adv["channels"].size(), 1u);
  EXPECT_EQ(adv["channels"][0]["topic"], "/tf_static");
  server.Publish(tf, 5, "static", 6);  // before anyone subscribes
  c.SendText(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":)" + std::to_string(tf) +
             "}]}");
  DataMessage d;
  ASSERT_TRUE(NextData(c, &d));
  EXPECT_EQ(d.payload, "static");
  EXPECT_EQ(d.time, 5u);
  server.SendStatus(1, "hello");
  const Json st = NextOp(c, "status");
  EXPECT_EQ(st["level"], 1);
  EXPECT_EQ(st["message"], "hello");
  server.RemoveChannel(tf);
  const Json un = NextOp(c, "unadvertise");
  EXPECT_EQ(un["channelIds"], Json::array({tf}));
  ASSERT_TRUE(WaitForSubscriptions(server, 0));
}

TEST(FoxgloveServer, NonWebSocketRequestGets400AndServerKeepsServing) {
  FoxgloveServer server(TestOptions());
  {
    TestClient http(server.port());
    http.SendRaw("GET / HTTP/1.1\r\nHost: localhost\r\n\r\n");
    const std::string resp = http.ReadRaw(kFunctionalTimeoutS);
    EXPECT_EQ(resp.rfind("HTTP/1.1 400 Bad Request", 0), 0u) << resp;
    EXPECT_NE(resp.find("no 'Upgrade: websocket' header"), std::string::npos) << resp;
  }
  {
    TestClient noproto(server.port());
    noproto.SendRaw(
        "GET / HTTP/1.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n");
    const std::string resp = noproto.ReadRaw(kFunctionalTimeoutS);
    EXPECT_EQ(resp.rfind("HTTP/1.1 400", 0), 0u) << resp;
    EXPECT_NE(resp.find("does not offer foxglove.websocket.v1"), std::string::npos) << resp;
  }
  {
    TestClient huge(server.port());
    huge.SendRaw("GET / HTTP/1.1\r\nX: " + std::string(20000, 'x'));
    EXPECT_NE(huge.ReadRaw(kFunctionalTimeoutS).find("request head longer than"),
              std::string::npos);
  }
  EXPECT_EQ(server.stats().handshakes_rejected, 3);
  TestClient ok(server.port());
  Open(ok);
}

TEST(FoxgloveServer, ClientErrorsGetStatusAndOthersKeepStreaming) {
  FoxgloveServer server(TestOptions());
  const uint32_t a = server.AddChannel(TestChannel("/a"));
  TestClient good(server.port()), bad(server.port());
  Open(good);
  Open(bad);
  good.SendText(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":)" + std::to_string(a) +
                "}]}");
  bad.SendText(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":)" + std::to_string(a) +
               "}]}");
  ASSERT_TRUE(WaitForSubscriptions(server, 2));
  auto expect_error = [&](const std::string& send, const std::string& want) {
    bad.SendText(send);
    const Json st = NextOp(bad, "status");
    ASSERT_TRUE(st.is_object()) << "no status message answered " << send;
    EXPECT_EQ(st.value("level", -1), 2) << send;
    EXPECT_NE(st.value("message", "").find(want), std::string::npos) << st.dump();
  };
  expect_error(R"({"op":"subscribe","subscriptions":[{"id":5,"channelId":999}]})",
               "unknown channel id 999");
  expect_error(
      R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":)" + std::to_string(a) + "}]}",
      "subscription id 1 is already in use");
  expect_error(
      R"({"op":"subscribe","subscriptions":[{"id":2,"channelId":)" + std::to_string(a) + "}]}",
      "is already subscribed");
  expect_error(R"({"op":"unsubscribe","subscriptionIds":[77]})", "unknown subscription id 77");
  expect_error("not json", "not JSON");
  expect_error("[1,2]", "JSON object with a string field \"op\"");
  expect_error(R"({"op":"getParameters","parameterNames":[]})", "'getParameters' not supported");
  expect_error(R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})",
               "unsigned 32-bit");
  const uint8_t mask[4] = {9, 9, 9, 9};
  bad.SendRaw(EncodeFrame(WsOpcode::kBinary, Bytes({0x01, 1, 0, 0, 0, 'x'}), mask));
  const Json bin = NextOp(bad, "status");
  ASSERT_TRUE(bin.is_object()) << "no status message answered a binary message";
  EXPECT_NE(bin.value("message", "").find("no clientPublish capability"), std::string::npos);
  // Still subscribed and served after all of that.
  server.Publish(a, 3, "ok", 2);
  DataMessage d;
  ASSERT_TRUE(NextData(bad, &d));
  EXPECT_EQ(d.payload, "ok");

  // Garbage frames (unmasked, reserved bits): a status naming it, close 1002, connection closed;
  // the good client keeps streaming.
  bad.SendRaw(Bytes({0x81, 0x03, 'a', 'b', 'c'}));
  const Json st = NextOp(bad, "status");
  ASSERT_TRUE(st.is_object()) << "no status message answered garbage frames";
  EXPECT_NE(st.value("message", "").find("client frame is not masked"), std::string::npos)
      << st.dump();
  WsMessage close_frame;
  ASSERT_TRUE(bad.Next(&close_frame, kFunctionalTimeoutS));
  EXPECT_EQ(close_frame.opcode, WsOpcode::kClose);
  EXPECT_EQ(Hex(close_frame.payload.substr(0, 2)), "03ea");   // 1002
  EXPECT_FALSE(bad.Next(&close_frame, kFunctionalTimeoutS));  // EOF
  server.Publish(a, 4, "still", 5);
  DataMessage g;
  ASSERT_TRUE(NextData(good, &g));
  EXPECT_EQ(g.payload, "ok");
  ASSERT_TRUE(NextData(good, &g));
  EXPECT_EQ(g.payload, "still");
  const FoxgloveServerStats s = server.stats();
  EXPECT_EQ(s.protocol_errors, 1);
  EXPECT_EQ(s.client_errors, 10);  // the 9 above and the protocol error's status
}

TEST(FoxgloveServer, SilentConnectionIsCutAfterTheHandshakeTimeout) {
  FoxgloveServerOptions o = TestOptions();
  o.handshake_timeout_s = 0.2;
  FoxgloveServer server(o);
  TestClient silent(server.port());
  silent.SendRaw("GET / HTTP/1.1\r\n");                // and never the rest
  EXPECT_EQ(silent.ReadRaw(kFunctionalTimeoutS), "");  // EOF, no response
  EXPECT_EQ(server.stats().handshake_timeouts, 1);
  TestClient ok(server.port());
  Open(ok);
}

TEST(FoxgloveServer, PingPongAndOrderlyClose) {
  FoxgloveServer server(TestOptions());
  TestClient c(server.port());
  Open(c);
  const uint8_t mask[4] = {5, 6, 7, 8};
  c.SendRaw(EncodeFrame(WsOpcode::kPing, "abc", mask));
  WsMessage m;
  ASSERT_TRUE(c.Next(&m, kFunctionalTimeoutS));
  EXPECT_EQ(m.opcode, WsOpcode::kPong);
  EXPECT_EQ(m.payload, "abc");
  c.SendRaw(EncodeFrame(WsOpcode::kClose, ClosePayload(kCloseNormal, "bye"), mask));
  ASSERT_TRUE(c.Next(&m, kFunctionalTimeoutS));
  EXPECT_EQ(m.opcode, WsOpcode::kClose);
  EXPECT_EQ(Hex(m.payload.substr(0, 2)), "03e8");  // 1000
}

TEST(FoxgloveServer, StalledClientIsBoundedAndDropsOldestWhileOthersGetEverything) {
  FoxgloveServerOptions o = TestOptions();
  o.max_queue_messages = 16;
  FoxgloveServer server(o);
  const uint32_t ch = server.AddChannel(TestChannel("/cloud"));
  TestClient fast(server.port());
  TestClient stalled(server.port(), /*rcvbuf=*/16 << 10);
  Open(fast);
  Open(stalled);
  const std::string sub =
      R"({"op":"subscribe","subscriptions":[{"id":3,"channelId":)" + std::to_string(ch) + "}]}";
  fast.SendText(sub);
  stalled.SendText(sub);
  ASSERT_TRUE(WaitForSubscriptions(server, 2));
  // From here on `stalled` never reads. The fast client reads in a thread; the test keeps at most
  // 8 messages in flight to it, so its queue (16) never overflows, whatever the machine's load.
  constexpr int kMessages = 300;
  constexpr size_t kSize = 64 << 10;  // 19.7 MB in all: far beyond the kernel's socket buffers
  std::atomic<int> received{0};
  std::atomic<bool> in_order{true};
  std::thread reader([&] {
    DataMessage d;
    for (int i = 0; i < kMessages; ++i) {
      if (!NextData(fast, &d)) break;
      if (d.time != static_cast<uint64_t>(i) || d.payload.size() != kSize) in_order = false;
      received = i + 1;
    }
  });
  std::string payload(kSize, 'p');
  for (int i = 0; i < kMessages; ++i) {
    for (int w = 0; w < 2000 && i - received.load() >= 8; ++w)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    server.Publish(ch, static_cast<uint64_t>(i), payload.data(), payload.size());
  }
  reader.join();
  EXPECT_EQ(received.load(), kMessages);
  EXPECT_TRUE(in_order.load());
  const FoxgloveServerStats s = server.stats();
  ASSERT_EQ(s.clients.size(), 2u);
  // Connections are numbered in accept order: the fast client connected first.
  const bool fast_first = s.clients[0].id < s.clients[1].id;
  const FoxgloveClientStats& f = s.clients[fast_first ? 0 : 1];
  const FoxgloveClientStats& st = s.clients[fast_first ? 1 : 0];
  EXPECT_EQ(f.dropped, 0);
  EXPECT_EQ(f.messages_sent, kMessages);
  EXPECT_GT(st.dropped, kMessages / 2) << "the kernel cannot hold more than a few MB";
  EXPECT_LE(st.queue_messages, o.max_queue_messages);
  // Every message is accounted for: dropped, sent, queued, or the one being written.
  const int64_t accounted = st.dropped + st.messages_sent + static_cast<int64_t>(st.queue_messages);
  EXPECT_GE(accounted, kMessages - 1);
  EXPECT_LE(accounted, kMessages);
  EXPECT_EQ(s.dropped, st.dropped);
  // Drop-oldest: reading again, the stalled client gets what the kernel and the frame being
  // written held (the first messages), then the newest ones its queue kept, up to the last.
  std::vector<uint64_t> times;
  DataMessage d;
  while (NextData(stalled, &d, kQuietS * 4)) {
    times.push_back(d.time);
    if (d.time == kMessages - 1) break;
  }
  ASSERT_GE(times.size(), o.max_queue_messages);
  for (size_t k = 1; k < times.size(); ++k) EXPECT_LT(times[k - 1], times[k]) << "out of order";
  for (size_t k = 0; k < o.max_queue_messages; ++k)
    EXPECT_EQ(times[times.size() - 1 - k], static_cast<uint64_t>(kMessages - 1 - k))
        << "the queue did not keep the newest messages";
}

TEST(FoxgloveServer, BadOptionsAndBusyPortAreNamed) {
  FoxgloveServerOptions o = TestOptions();
  o.port = 70000;
  EXPECT_NE(
      InputErrorMessage([&] { FoxgloveServer s(o); }).find("FoxgloveServerOptions.port 70000"),
      std::string::npos);
  o = TestOptions();
  o.address = "localhost";
  EXPECT_NE(InputErrorMessage([&] { FoxgloveServer s(o); }).find("'localhost': not an IPv4"),
            std::string::npos);
  o = TestOptions();
  o.max_queue_messages = 0;
  EXPECT_NE(InputErrorMessage([&] { FoxgloveServer s(o); }).find("max_queue_messages"),
            std::string::npos);
  FoxgloveServer first(TestOptions());
  o = TestOptions();
  o.port = first.port();
  try {
    FoxgloveServer second(o);
    ADD_FAILURE() << "a second server bound the same port";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot listen on 127.0.0.1:" + std::to_string(o.port)),
              std::string::npos)
        << e.what();
  }
  EXPECT_NE(InputErrorMessage([&] {
              first.AddChannel(FoxgloveChannel{});
            }).find("FoxgloveChannel.topic: empty"),
            std::string::npos);
}

}  // namespace
}  // namespace tp::transport::foxglove
