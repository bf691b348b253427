// sink/foxglove's WebSocket layer (modules/sink/foxglove/websocket_server.cpp, compiled in) against
// a raw-socket client written here: RFC 6455's handshake example, masked, fragmented and long
// frames, ping/pong, the closing handshake, refused handshakes, two clients, and the bounded queue
// of a client that does not read.
#include "websocket_server.hpp"
#include "raw_client.hpp"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace tether::foxglove {
namespace {

// ThreadSanitizer makes every memory write several times slower: 100 MB of messages take seconds
// to fill and copy before any enqueueing happens.
#if defined(__SANITIZE_THREAD__)
constexpr double kEnqueueSeconds = 30.0;
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
constexpr double kEnqueueSeconds = 30.0;
#else
constexpr double kEnqueueSeconds = 5.0;
#endif
#else
constexpr double kEnqueueSeconds = 5.0;
#endif

/// A server that echoes every message and counts its clients.
struct EchoServer {
  explicit EchoServer(WebSocketOptions options = {}) {
    options.port = 0;
    options.subprotocol = "foxglove.websocket.v1";
    WebSocketHandlers h;
    h.on_open = [this](ClientId c) {
      std::lock_guard<std::mutex> lock(mutex);
      opened.push_back(c);
    };
    h.on_close = [this](ClientId) { ++closed; };
    h.on_text = [this](ClientId c, const std::string& t) { server->send_text(c, t); };
    h.on_binary = [this](ClientId c, const std::string& b) {
      server->send_binary(c, "", std::make_shared<const std::string>(b), false);
    };
    server = std::make_unique<WebSocketServer>(options, std::move(h));
    std::string error;
    started = server->start(&error);
    EXPECT_TRUE(started) << error;
  }
  std::vector<ClientId> clients() {
    std::lock_guard<std::mutex> lock(mutex);
    return opened;
  }
  bool wait_clients(std::size_t n) {
    const auto deadline = Clock::now() + std::chrono::seconds(5);
    while (clients().size() < n && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    return clients().size() >= n;
  }
  std::unique_ptr<WebSocketServer> server;
  bool started = false;
  std::mutex mutex;
  std::vector<ClientId> opened;
  std::atomic<int> closed{0};
};

TEST(WebSocket, AcceptKeyIsRfc6455sExample) {
  // RFC 6455, section 1.3: the sample nonce and the accept value it gives.
  EXPECT_EQ(websocket_accept_key("dGhlIHNhbXBsZSBub25jZQ=="), "s3pPLMBiTxaQ9kYGzzhZRbK+xOo=");
}

TEST(WebSocket, Base64IsRfc4648) {
  // RFC 4648, section 10.
  const std::vector<std::pair<std::string, std::string>> vectors = {{"", ""},
                                                                    {"f", "Zg=="},
                                                                    {"fo", "Zm8="},
                                                                    {"foo", "Zm9v"},
                                                                    {"foob", "Zm9vYg=="},
                                                                    {"fooba", "Zm9vYmE="},
                                                                    {"foobar", "Zm9vYmFy"}};
  for (const auto& [in, out] : vectors) EXPECT_EQ(base64_encode(in.data(), in.size()), out) << in;
  const unsigned char bytes[] = {0x00, 0xff, 0xfe, 0x80};
  EXPECT_EQ(base64_encode(bytes, sizeof bytes), "AP/+gA==");
}

TEST(WebSocket, HandshakeAnswersWithTheAcceptKeyAndTheSubprotocol) {
  EchoServer s;
  ASSERT_TRUE(s.started);
  ASSERT_GT(s.server->port(), 0);
  RawClient c(s.server->port());
  ASSERT_TRUE(c.connected());
  c.send_raw(RawClient::upgrade_request("dGhlIHNhbXBsZSBub25jZQ==", "other.v2, foxglove.websocket.v1"));
  const std::string head = c.read_http_head();
  EXPECT_EQ(head.rfind("HTTP/1.1 101 Switching Protocols\r\n", 0), 0u) << head;
  EXPECT_NE(head.find("Sec-WebSocket-Accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo=\r\n"), std::string::npos) << head;
  EXPECT_NE(head.find("Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n"), std::string::npos) << head;
  EXPECT_TRUE(s.wait_clients(1));
  EXPECT_EQ(s.server->num_clients(), 1u);
}

TEST(WebSocket, MaskedTextAndLongBinaryMessagesAreEchoedUnmasked) {
  EchoServer s;
  RawClient c(s.server->port());
  ASSERT_TRUE(c.handshake());
  c.send_raw(RawClient::frame(0x1, "{\"op\":\"subscribe\"}"));
  auto f = c.read_frame();
  ASSERT_TRUE(f);
  EXPECT_TRUE(f->fin);
  EXPECT_FALSE(f->masked);  // servers never mask (RFC 6455 5.1)
  EXPECT_EQ(f->opcode, 0x1);
  EXPECT_EQ(f->payload, "{\"op\":\"subscribe\"}");
  // 16-bit and 64-bit lengths.
  for (const std::size_t n : {300u, 70000u}) {
    std::string payload(n, '\0');
    for (std::size_t i = 0; i < n; ++i) payload[i] = static_cast<char>(i * 7);
    c.send_raw(RawClient::frame(0x2, payload));
    f = c.read_frame();
    ASSERT_TRUE(f) << n;
    EXPECT_EQ(f->opcode, 0x2);
    EXPECT_EQ(f->payload, payload) << n;
  }
}

TEST(WebSocket, FragmentedMessageWithAPingInsideIsReassembled) {
  EchoServer s;
  RawClient c(s.server->port());
  ASSERT_TRUE(c.handshake());
  // One frame written in pieces, then a message in three fragments with a ping between them.
  const std::string split = RawClient::frame(0x1, "split");
  c.send_raw(split.substr(0, 3));
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  c.send_raw(split.substr(3));
  auto f = c.read_frame();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->payload, "split");
  c.send_raw(RawClient::frame(0x1, "Hel", false) + RawClient::frame(0x9, "are you there") + RawClient::frame(0x0, "lo, ", false) +
             RawClient::frame(0x0, "world", true));
  f = c.read_frame();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->opcode, 0xA);  // pong, same payload
  EXPECT_EQ(f->payload, "are you there");
  f = c.read_frame();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->opcode, 0x1);
  EXPECT_EQ(f->payload, "Hello, world");
}

TEST(WebSocket, CloseIsAnsweredWithTheSameCodeThenTheConnectionEnds) {
  EchoServer s;
  RawClient c(s.server->port());
  ASSERT_TRUE(c.handshake());
  ASSERT_TRUE(s.wait_clients(1));
  c.send_raw(RawClient::frame(0x8, std::string("\x03\xe8", 2) + "bye"));
  auto f = c.read_frame();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->opcode, 0x8);
  ASSERT_GE(f->payload.size(), 2u);
  EXPECT_EQ(static_cast<unsigned char>(f->payload[0]) << 8 | static_cast<unsigned char>(f->payload[1]), 1000);
  EXPECT_TRUE(c.sees_eof());
  const auto deadline = Clock::now() + std::chrono::seconds(5);
  while (s.closed.load() < 1 && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  EXPECT_EQ(s.closed.load(), 1);
  EXPECT_EQ(s.server->num_clients(), 0u);
}

TEST(WebSocket, UnmaskedClientFrameIsAProtocolError) {
  EchoServer s;
  RawClient c(s.server->port());
  ASSERT_TRUE(c.handshake());
  c.send_raw(RawClient::frame(0x1, "not masked", true, false));
  auto f = c.read_frame();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->opcode, 0x8);
  ASSERT_GE(f->payload.size(), 2u);
  EXPECT_EQ(static_cast<unsigned char>(f->payload[0]) << 8 | static_cast<unsigned char>(f->payload[1]), 1002);
  EXPECT_TRUE(c.sees_eof());
}

TEST(WebSocket, BadHandshakesAreRefused) {
  EchoServer s;
  struct Case {
    std::string request, status;
  };
  const std::vector<Case> cases = {
      {RawClient::upgrade_request("", "foxglove.websocket.v1"), "HTTP/1.1 400"},                                // no key
      {RawClient::upgrade_request("dGhlIHNhbXBsZSBub25jZQ==", "mqtt"), "HTTP/1.1 400"},                         // wrong protocol
      {"GET / HTTP/1.1\r\nHost: x\r\n\r\n", "HTTP/1.1 400"},                                                    // plain HTTP
      {RawClient::upgrade_request("dGhlIHNhbXBsZSBub25jZQ==", "foxglove.websocket.v1", "8"), "HTTP/1.1 426"}};  // old version
  for (const Case& k : cases) {
    RawClient c(s.server->port());
    ASSERT_TRUE(c.connected());
    c.send_raw(k.request);
    const std::string head = c.read_http_head();
    EXPECT_EQ(head.rfind(k.status, 0), 0u) << k.request << "\n->\n" << head;
    EXPECT_TRUE(c.sees_eof()) << k.request;
  }
  EXPECT_TRUE(s.clients().empty());
}

TEST(WebSocket, AConnectionThatNeverUpgradesIsClosed) {
  WebSocketOptions options;
  options.handshake_timeout_s = 0.2;
  EchoServer s(options);
  RawClient c(s.server->port());
  ASSERT_TRUE(c.connected());
  c.send_raw("GET / HTTP/1.1\r\n");  // and nothing more
  const auto t0 = Clock::now();
  EXPECT_TRUE(c.sees_eof(3.0));
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 2.0);
  EXPECT_TRUE(s.clients().empty());
}

TEST(WebSocket, TwoClientsGetTheirOwnMessages) {
  EchoServer s;
  RawClient a(s.server->port()), b(s.server->port());
  ASSERT_TRUE(a.handshake());
  ASSERT_TRUE(b.handshake());
  ASSERT_TRUE(s.wait_clients(2));
  const std::vector<ClientId> ids = s.clients();
  ASSERT_NE(ids[0], ids[1]);
  const auto body = std::make_shared<const std::string>("shared body");
  for (const ClientId id : ids) EXPECT_TRUE(s.server->send_binary(id, "to " + std::to_string(id) + ": ", body, false));
  // Which socket was accepted first is the kernel's business: match by content.
  auto fa = a.read_frame(), fb = b.read_frame();
  ASSERT_TRUE(fa);
  ASSERT_TRUE(fb);
  EXPECT_NE(fa->payload, fb->payload);
  for (const auto* f : {&*fa, &*fb}) {
    EXPECT_EQ(f->opcode, 0x2);
    EXPECT_NE(f->payload.find(": shared body"), std::string::npos) << f->payload;
  }
  a.send_raw(RawClient::frame(0x1, "from a"));
  b.send_raw(RawClient::frame(0x1, "from b"));
  fa = a.read_frame();
  fb = b.read_frame();
  ASSERT_TRUE(fa);
  ASSERT_TRUE(fb);
  EXPECT_EQ(fa->payload, "from a");
  EXPECT_EQ(fb->payload, "from b");
}

TEST(WebSocket, AClientThatDoesNotReadLosesOldDroppableMessagesAndNothingBlocks) {
  WebSocketOptions options;
  options.max_queue_bytes = 4u << 20;
  EchoServer s(options);
  RawClient c(s.server->port());
  ASSERT_TRUE(c.handshake());
  ASSERT_TRUE(s.wait_clients(1));
  const ClientId id = s.clients()[0];
  const int n = 100;  // 100 MB offered to a client that reads nothing
  const auto t0 = Clock::now();
  for (int i = 0; i < n; ++i) {
    std::string body(1u << 20, static_cast<char>('a' + i % 26));
    ASSERT_TRUE(
        s.server->send_binary(id, "#" + std::to_string(i) + " ", std::make_shared<const std::string>(std::move(body)), true));
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_LT(seconds, kEnqueueSeconds);  // enqueueing never waits for the client
  const WebSocketClientStats st = s.server->stats(id);
  EXPECT_LE(st.queued_bytes, options.max_queue_bytes + (1u << 20) + 64);
  // The kernel's socket buffers take some megabytes; the rest beyond the queue's 4 MB is dropped.
  EXPECT_GE(st.dropped, static_cast<std::uint64_t>(n / 2));
  // What is left arrives whole and in order, and ends with the newest message.
  int last = -1;
  for (;;) {
    auto f = c.read_frame(2.0);
    if (!f) break;
    ASSERT_EQ(f->opcode, 0x2);
    ASSERT_EQ(f->payload.size(), (1u << 20) + f->payload.find(' ') + 1);
    const int k = std::stoi(f->payload.substr(1, f->payload.find(' ') - 1));
    EXPECT_GT(k, last);
    last = k;
  }
  EXPECT_EQ(last, n - 1);
}

TEST(WebSocket, AClientThatStopsReadingWhatMayNotBeDroppedIsDisconnected) {
  WebSocketOptions options;
  options.max_queue_bytes = 1u << 20;
  EchoServer s(options);
  RawClient c(s.server->port());
  ASSERT_TRUE(c.handshake());
  ASSERT_TRUE(s.wait_clients(1));
  const ClientId id = s.clients()[0];
  const auto body = std::make_shared<const std::string>(1u << 20, 'p');
  // Sent until refused (the server hung up), at most 10 s: the sender is never blocked.
  const auto give_up = Clock::now() + std::chrono::seconds(10);
  bool refused = false;
  while (!refused && Clock::now() < give_up) {
    refused = !s.server->send_binary(id, "", body, false);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_TRUE(refused);
  const auto deadline = Clock::now() + std::chrono::seconds(5);
  while (s.closed.load() < 1 && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  EXPECT_EQ(s.closed.load(), 1);
  EXPECT_EQ(s.server->num_clients(), 0u);
}

TEST(WebSocket, StopSendsGoingAwayToEveryClient) {
  EchoServer s;
  RawClient c(s.server->port());
  ASSERT_TRUE(c.handshake());
  ASSERT_TRUE(s.wait_clients(1));
  s.server->stop(2.0);
  auto f = c.read_frame();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->opcode, 0x8);
  ASSERT_GE(f->payload.size(), 2u);
  EXPECT_EQ(static_cast<unsigned char>(f->payload[0]) << 8 | static_cast<unsigned char>(f->payload[1]), 1001);
  EXPECT_TRUE(c.sees_eof());
}

}  // namespace
}  // namespace tether::foxglove
