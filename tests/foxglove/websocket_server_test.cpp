// sink/foxglove's WebSocket layer (modules/sink/foxglove/websocket_server.cpp, compiled in) against
// a raw-socket client written here: RFC 6455's handshake example, masked, fragmented and long
// frames, ping/pong, the closing handshake, refused handshakes, two clients, and the bounded queue
// of a client that does not read.
#include "websocket_server.hpp"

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

using Clock = std::chrono::steady_clock;

/// A blocking TCP client on loopback with a receive timeout: every read is bounded in time.
class RawClient {
 public:
  explicit RawClient(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~RawClient() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool connected() const { return connected_; }
  int fd() const { return fd_; }

  void send_raw(const std::string& bytes) {
    ASSERT_EQ(::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL), static_cast<ssize_t>(bytes.size()));
  }

  /// Reads until `n` bytes are buffered or `timeout_s` passes; false on a timeout or EOF.
  bool fill(std::size_t n, double timeout_s = 5.0) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (buffer_.size() < n) {
      const int left = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count());
      if (left <= 0) return false;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, left) <= 0) return false;
      char chunk[65536];
      const ssize_t got = ::recv(fd_, chunk, sizeof chunk, 0);
      if (got <= 0) {
        eof_ = true;
        return false;
      }
      buffer_.append(chunk, static_cast<std::size_t>(got));
    }
    return true;
  }

  /// The HTTP response head (up to the blank line).
  std::string read_http_head() {
    const auto deadline = Clock::now() + std::chrono::seconds(5);
    while (buffer_.find("\r\n\r\n") == std::string::npos && Clock::now() < deadline)
      if (!fill(buffer_.size() + 1)) break;
    const std::size_t end = buffer_.find("\r\n\r\n");
    if (end == std::string::npos) return buffer_;
    std::string head = buffer_.substr(0, end + 4);
    buffer_.erase(0, end + 4);
    return head;
  }

  bool handshake(const std::string& protocol = "foxglove.websocket.v1") {
    send_raw(upgrade_request("dGhlIHNhbXBsZSBub25jZQ==", protocol));
    return read_http_head().rfind("HTTP/1.1 101", 0) == 0;
  }

  static std::string upgrade_request(const std::string& key, const std::string& protocol, const std::string& version = "13") {
    std::string r = "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: keep-alive, Upgrade\r\n";
    if (!key.empty()) r += "Sec-WebSocket-Key: " + key + "\r\n";
    r += "Sec-WebSocket-Version: " + version + "\r\n";
    if (!protocol.empty()) r += "Sec-WebSocket-Protocol: " + protocol + "\r\n";
    return r + "\r\n";
  }

  /// A client frame: masked (unless told), FIN as given.
  static std::string frame(int opcode, const std::string& payload, bool fin = true, bool masked = true) {
    std::string f;
    f.push_back(static_cast<char>((fin ? 0x80 : 0) | opcode));
    const char mask_bit = masked ? static_cast<char>(0x80) : 0;
    if (payload.size() < 126) {
      f.push_back(static_cast<char>(mask_bit | static_cast<char>(payload.size())));
    } else if (payload.size() <= 0xffff) {
      f.push_back(static_cast<char>(mask_bit | 126));
      f.push_back(static_cast<char>(payload.size() >> 8));
      f.push_back(static_cast<char>(payload.size() & 0xff));
    } else {
      f.push_back(static_cast<char>(mask_bit | 127));
      for (int s = 56; s >= 0; s -= 8) f.push_back(static_cast<char>((static_cast<std::uint64_t>(payload.size()) >> s) & 0xff));
    }
    const unsigned char mask[4] = {0x37, 0xfa, 0x21, 0x3d};
    if (masked) f.append(reinterpret_cast<const char*>(mask), 4);
    for (std::size_t i = 0; i < payload.size(); ++i)
      f.push_back(masked ? static_cast<char>(payload[i] ^ static_cast<char>(mask[i & 3])) : payload[i]);
    return f;
  }

  struct Frame {
    bool fin = false;
    bool masked = false;
    int opcode = -1;
    std::string payload;
  };
  /// The next server frame, or nothing within the timeout.
  std::optional<Frame> read_frame(double timeout_s = 5.0) {
    if (!fill(2, timeout_s)) return std::nullopt;
    Frame f;
    const auto* p = reinterpret_cast<const unsigned char*>(buffer_.data());
    f.fin = (p[0] & 0x80) != 0;
    f.opcode = p[0] & 0x0f;
    f.masked = (p[1] & 0x80) != 0;
    std::uint64_t n = p[1] & 0x7f;
    std::size_t header = 2;
    if (n == 126) {
      if (!fill(4, timeout_s)) return std::nullopt;
      p = reinterpret_cast<const unsigned char*>(buffer_.data());
      n = (std::uint64_t{p[2]} << 8) | p[3];
      header = 4;
    } else if (n == 127) {
      if (!fill(10, timeout_s)) return std::nullopt;
      p = reinterpret_cast<const unsigned char*>(buffer_.data());
      n = 0;
      for (int k = 0; k < 8; ++k) n = (n << 8) | p[2 + k];
      header = 10;
    }
    if (!fill(header + n, timeout_s)) return std::nullopt;
    f.payload = buffer_.substr(header, n);
    buffer_.erase(0, header + n);
    return f;
  }

  /// True when the server closed the connection within the timeout (after what is buffered).
  bool sees_eof(double timeout_s = 5.0) {
    buffer_.clear();
    while (!eof_ && fill(buffer_.size() + 1, timeout_s)) buffer_.clear();
    return eof_;
  }

 private:
  int fd_ = -1;
  bool connected_ = false;
  bool eof_ = false;
  std::string buffer_;
};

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
  EXPECT_LT(seconds, 5.0);  // enqueueing never waits for the client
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
