// A raw-socket WebSocket client for sink/foxglove's tests: what goes on the wire is written here
// byte by byte (masked, fragmented, malformed at will), and every read is bounded in time.
#pragma once

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

namespace tether::foxglove {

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

}  // namespace tether::foxglove
