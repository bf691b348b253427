#include "websocket_server.hpp"

#include <openssl/evp.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <vector>

namespace tether::foxglove {
namespace {

constexpr const char* kGuid = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11";  // RFC 6455, section 1.3

std::string lower(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

std::string trim(const std::string& s) {
  const std::size_t b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

/// The comma-separated tokens of a header value, trimmed.
std::vector<std::string> tokens(const std::string& value) {
  std::vector<std::string> out;
  std::size_t begin = 0;
  while (begin <= value.size()) {
    const std::size_t comma = std::min(value.find(',', begin), value.size());
    if (std::string t = trim(value.substr(begin, comma - begin)); !t.empty()) out.push_back(std::move(t));
    begin = comma + 1;
  }
  return out;
}

bool has_token(const std::string& value, const std::string& token) {
  for (const std::string& t : tokens(value))
    if (lower(t) == token) return true;
  return false;
}

/// A server frame's header: FIN set, never masked (RFC 6455 5.1), the shortest length form.
std::string frame_header(int opcode, std::size_t length) {
  std::string h;
  h.push_back(static_cast<char>(0x80 | opcode));
  if (length < 126) {
    h.push_back(static_cast<char>(length));
  } else if (length <= 0xffff) {
    h.push_back(static_cast<char>(126));
    h.push_back(static_cast<char>(length >> 8));
    h.push_back(static_cast<char>(length & 0xff));
  } else {
    h.push_back(static_cast<char>(127));
    for (int shift = 56; shift >= 0; shift -= 8)
      h.push_back(static_cast<char>((static_cast<std::uint64_t>(length) >> shift) & 0xff));
  }
  return h;
}

std::string http_error(int code, const std::string& reason, const std::string& text, const std::string& extra = "") {
  const std::string body = text + "\n";
  return "HTTP/1.1 " + std::to_string(code) + " " + reason +
         "\r\nContent-Type: text/plain\r\nContent-Length: " + std::to_string(body.size()) + "\r\n" + extra +
         "Connection: close\r\n\r\n" + body;
}

}  // namespace

std::string websocket_accept_key(const std::string& key) {
  const std::string input = key + kGuid;
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_Digest(input.data(), input.size(), digest, &length, EVP_sha1(), nullptr) != 1) return "";
  return base64_encode(digest, length);
}

WebSocketServer::WebSocketServer(WebSocketOptions options, WebSocketHandlers handlers)
    : options_(std::move(options)), handlers_(std::move(handlers)) {}

WebSocketServer::~WebSocketServer() { stop(0.0); }

bool WebSocketServer::start(std::string* error) {
  const std::string where = options_.host + ":" + std::to_string(options_.port);
  const auto fail = [&](const std::string& what) {
    if (error) *error = where + ": " + what;
    if (listen_fd_ >= 0) ::close(listen_fd_);
    listen_fd_ = -1;
    return false;
  };
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE;
  addrinfo* found = nullptr;
  const std::string port = std::to_string(options_.port);
  if (const int rc = ::getaddrinfo(options_.host.empty() ? nullptr : options_.host.c_str(), port.c_str(), &hints, &found);
      rc != 0) {
    return fail(::gai_strerror(rc));
  }
  std::string last = "no address to listen on";
  for (addrinfo* a = found; a != nullptr && listen_fd_ < 0; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC | SOCK_NONBLOCK, a->ai_protocol);
    if (fd < 0) {
      last = std::strerror(errno);
      continue;
    }
    const int one = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (::bind(fd, a->ai_addr, a->ai_addrlen) == 0 && ::listen(fd, 16) == 0) {
      listen_fd_ = fd;
    } else {
      last = std::strerror(errno);
      ::close(fd);
    }
  }
  ::freeaddrinfo(found);
  if (listen_fd_ < 0) return fail(last);
  sockaddr_storage bound{};
  socklen_t length = sizeof bound;
  if (::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&bound), &length) != 0) return fail(std::strerror(errno));
  port_ = ntohs(bound.ss_family == AF_INET6 ? reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port
                                            : reinterpret_cast<sockaddr_in*>(&bound)->sin_port);
  if (::pipe2(wake_fds_, O_NONBLOCK | O_CLOEXEC) != 0) return fail(std::string("pipe: ") + std::strerror(errno));
  stopping_ = false;
  thread_ = std::thread([this] { run(); });
  return true;
}

void WebSocketServer::stop(double flush_timeout_s) {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& [id, c] : clients_) {
      if (c.open && !c.closing) queue_close(c, 1001, "server shutting down");
    }
  }
  wake();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(flush_timeout_s);
  while (!all_flushed() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  stopping_ = true;
  wake();
  thread_.join();
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& [id, c] : clients_) ::close(c.fd);
  clients_.clear();
  ::close(listen_fd_);
  ::close(wake_fds_[0]);
  ::close(wake_fds_[1]);
  listen_fd_ = wake_fds_[0] = wake_fds_[1] = -1;
}

bool WebSocketServer::send_text(ClientId client, std::string text) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = clients_.find(client);
    if (it == clients_.end() || !it->second.open || it->second.closing) return false;
    OutFrame f;
    f.head = frame_header(0x1, text.size()) + text;
    enqueue(it->second, std::move(f));
  }
  wake();
  return true;
}

bool WebSocketServer::send_binary(ClientId client, std::string prefix, std::shared_ptr<const std::string> body, bool droppable) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = clients_.find(client);
    if (it == clients_.end() || !it->second.open || it->second.closing) return false;
    OutFrame f;
    f.head = frame_header(0x2, prefix.size() + (body ? body->size() : 0)) + prefix;
    f.body = std::move(body);
    f.droppable = droppable;
    enqueue(it->second, std::move(f));
  }
  wake();
  return true;
}

void WebSocketServer::close(ClientId client, std::uint16_t code, const std::string& reason) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = clients_.find(client);
    if (it == clients_.end() || !it->second.open || it->second.closing) return;
    queue_close(it->second, code, reason);
  }
  wake();
}

std::size_t WebSocketServer::num_clients() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<std::size_t>(
      std::count_if(clients_.begin(), clients_.end(), [](const auto& kv) { return kv.second.open && !kv.second.closing; }));
}

bool WebSocketServer::all_flushed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return std::all_of(clients_.begin(), clients_.end(), [](const auto& kv) { return kv.second.out.empty(); });
}

WebSocketClientStats WebSocketServer::stats(ClientId client) const {
  std::lock_guard<std::mutex> lock(mutex_);
  WebSocketClientStats s;
  if (auto it = clients_.find(client); it != clients_.end()) {
    s.queued_bytes = it->second.out_bytes;
    s.queued = it->second.out.size();
    s.dropped = it->second.dropped;
  }
  return s;
}

void WebSocketServer::wake() {
  if (wake_fds_[1] < 0) return;
  const char byte = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_fds_[1], &byte, 1);  // full pipe: already woken
}

void WebSocketServer::enqueue(Client& c, OutFrame frame) {
  const std::size_t size = frame.size();
  if (frame.droppable) {
    // Oldest droppable first; the frame on the wire (partly sent) stays.
    while (c.out_bytes + size > options_.max_queue_bytes) {
      auto victim = std::find_if(c.out.begin(), c.out.end(), [](const OutFrame& f) { return f.droppable && f.sent == 0; });
      if (victim == c.out.end()) {
        ++c.dropped;
        return;
      }
      c.out_bytes -= victim->size();
      c.out.erase(victim);
      ++c.dropped;
    }
  } else if (c.out_bytes + size > 4 * options_.max_queue_bytes) {
    c.kill = true;  // stalled with messages that may not be lost: the server thread hangs up
    return;
  }
  c.out_bytes += size;
  c.out.push_back(std::move(frame));
}

void WebSocketServer::queue_close(Client& c, std::uint16_t code, const std::string& reason) {
  std::string payload;
  payload.push_back(static_cast<char>(code >> 8));
  payload.push_back(static_cast<char>(code & 0xff));
  payload += reason.substr(0, 123);
  OutFrame f;
  f.head = frame_header(0x8, payload.size()) + payload;
  c.out_bytes += f.size();
  c.out.push_back(std::move(f));
  c.closing = true;
  c.close_after_flush = true;
}

void WebSocketServer::run() {
  std::vector<pollfd> fds;
  std::vector<ClientId> ids;
  while (!stopping_) {
    fds.clear();
    ids.clear();
    fds.push_back({listen_fd_, POLLIN, 0});
    fds.push_back({wake_fds_[0], POLLIN, 0});
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& [id, c] : clients_) {
        fds.push_back({c.fd, static_cast<short>(POLLIN | (c.out.empty() ? 0 : POLLOUT)), 0});
        ids.push_back(id);
      }
    }
    if (::poll(fds.data(), fds.size(), 200) < 0 && errno != EINTR) break;
    if (fds[1].revents & POLLIN) {
      char buffer[256];
      while (::read(wake_fds_[0], buffer, sizeof buffer) > 0) {
      }
    }
    std::deque<Event> events;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (fds[0].revents & POLLIN) accept_clients();
      for (std::size_t k = 0; k < ids.size(); ++k) {
        auto it = clients_.find(ids[k]);
        if (it == clients_.end()) continue;
        Client& c = it->second;
        const short re = fds[k + 2].revents;
        bool keep = !c.kill;
        if (keep && (re & (POLLIN | POLLHUP | POLLERR))) keep = read_client(c, events);
        if (keep && !c.out.empty()) keep = write_client(c);
        if (keep && c.out.empty() && c.close_after_flush) keep = false;
        if (!keep) drop_client(ids[k], events);
      }
      // Clients killed since the poll set was made, and connections that never upgraded.
      const auto now = std::chrono::steady_clock::now();
      const auto handshake_timeout = std::chrono::duration<double>(options_.handshake_timeout_s);
      for (auto it = clients_.begin(); it != clients_.end();) {
        Client& c = (it++)->second;
        if (c.kill || (!c.open && !c.close_after_flush && now - c.accepted > handshake_timeout)) drop_client(c.id, events);
      }
    }
    dispatch(events);
  }
}

void WebSocketServer::accept_clients() {
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;  // EAGAIN, or an error that the next poll shows again
    Client c;
    c.fd = fd;
    c.id = next_id_++;
    c.accepted = std::chrono::steady_clock::now();
    clients_.emplace(c.id, std::move(c));
  }
}

bool WebSocketServer::read_client(Client& c, std::deque<Event>& events) {
  char buffer[1 << 16];
  for (int round = 0; round < 16; ++round) {  // at most 1 MB a turn: other clients get their share
    const ssize_t n = ::recv(c.fd, buffer, sizeof buffer, 0);
    if (n == 0) return false;  // the peer closed its end
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) break;
      return false;
    }
    if (c.close_after_flush) continue;  // closing: what comes now is not read
    c.in.append(buffer, static_cast<std::size_t>(n));
    if (!c.open && !handshake(c, events)) return false;
    if (c.open && !parse_frames(c, events)) return false;
  }
  return true;
}

bool WebSocketServer::handshake(Client& c, std::deque<Event>& events) {
  const std::size_t end = c.in.find("\r\n\r\n");
  const auto refuse = [&](int code, const std::string& reason, const std::string& text, const std::string& extra = "") {
    OutFrame f;
    f.head = http_error(code, reason, text, extra);
    c.out_bytes += f.size();
    c.out.push_back(std::move(f));
    c.close_after_flush = true;
    c.in.clear();
    return true;
  };
  if (end == std::string::npos) {
    if (c.in.size() > options_.max_handshake_bytes) return refuse(431, "Request Header Fields Too Large", "request too long");
    return true;  // more to come
  }
  const std::string request = c.in.substr(0, end);
  c.in.erase(0, end + 4);
  std::map<std::string, std::string> headers;
  std::size_t line_end = request.find("\r\n");
  const std::string request_line = request.substr(0, line_end);
  while (line_end != std::string::npos) {
    const std::size_t begin = line_end + 2;
    line_end = request.find("\r\n", begin);
    const std::string line = request.substr(begin, line_end == std::string::npos ? std::string::npos : line_end - begin);
    const std::size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string& value = headers[lower(trim(line.substr(0, colon)))];
    value += (value.empty() ? "" : ", ") + trim(line.substr(colon + 1));
  }
  if (request_line.rfind("GET ", 0) != 0 || request_line.find(" HTTP/1.1") == std::string::npos)
    return refuse(400, "Bad Request", "a WebSocket upgrade is a GET with HTTP/1.1");
  if (!has_token(headers["upgrade"], "websocket") || !has_token(headers["connection"], "upgrade"))
    return refuse(400, "Bad Request", "this is a WebSocket server: Upgrade: websocket and Connection: Upgrade expected");
  const std::string key = headers["sec-websocket-key"];
  if (key.size() != 24 || key.compare(22, 2, "==") != 0)
    return refuse(400, "Bad Request", "Sec-WebSocket-Key missing or not 16 bytes in base64");
  if (headers["sec-websocket-version"] != "13")
    return refuse(426, "Upgrade Required", "WebSocket version 13 only", "Sec-WebSocket-Version: 13\r\n");
  std::string protocol;
  const std::vector<std::string> offered = tokens(headers["sec-websocket-protocol"]);
  if (!options_.subprotocol.empty() && !offered.empty()) {
    if (std::find(offered.begin(), offered.end(), options_.subprotocol) == offered.end())
      return refuse(400, "Bad Request", "subprotocol " + options_.subprotocol + " expected");
    protocol = options_.subprotocol;
  }
  OutFrame f;
  f.head = "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Accept: " +
           websocket_accept_key(key) + "\r\n" + (protocol.empty() ? "" : "Sec-WebSocket-Protocol: " + protocol + "\r\n") + "\r\n";
  c.out_bytes += f.size();
  c.out.push_back(std::move(f));
  c.open = true;
  events.push_back({Event::kOpen, c.id, {}});
  return true;
}

bool WebSocketServer::parse_frames(Client& c, std::deque<Event>& events) {
  std::size_t at = 0;
  const auto fail = [&](std::uint16_t code, const std::string& reason) {
    if (!c.closing) queue_close(c, code, reason);
    c.close_after_flush = true;
    c.in.clear();
    return true;  // the close frame goes out, then the connection
  };
  while (c.in.size() - at >= 2) {
    const auto* p = reinterpret_cast<const unsigned char*>(c.in.data()) + at;
    const std::size_t available = c.in.size() - at;
    const bool fin = (p[0] & 0x80) != 0;
    const int opcode = p[0] & 0x0f;
    const bool masked = (p[1] & 0x80) != 0;
    std::uint64_t length = p[1] & 0x7f;
    std::size_t header = 2;
    if (length == 126) {
      if (available < 4) break;
      length = (std::uint64_t{p[2]} << 8) | p[3];
      header = 4;
    } else if (length == 127) {
      if (available < 10) break;
      length = 0;
      for (int k = 0; k < 8; ++k) length = (length << 8) | p[2 + k];
      header = 10;
    }
    if ((p[0] & 0x70) != 0) return fail(1002, "reserved bits set");
    if (!masked) return fail(1002, "client frames must be masked");
    if (length > options_.max_message_bytes) return fail(1009, "message too big");
    header += 4;
    if (available < header + length) break;
    const unsigned char* mask = p + header - 4;
    std::string payload(reinterpret_cast<const char*>(p + header), static_cast<std::size_t>(length));
    for (std::size_t k = 0; k < payload.size(); ++k) payload[k] = static_cast<char>(payload[k] ^ mask[k & 3]);
    at += header + static_cast<std::size_t>(length);
    if (opcode & 0x8) {  // control frames: whole, short, and allowed between fragments
      if (!fin || length > 125) return fail(1002, "fragmented or long control frame");
      if (opcode == 0x8) {
        std::uint16_t code = 1000;
        if (payload.size() >= 2)
          code =
              static_cast<std::uint16_t>((static_cast<unsigned char>(payload[0]) << 8) | static_cast<unsigned char>(payload[1]));
        if (!c.closing) queue_close(c, code, "");  // the reply echoes the code (RFC 6455 5.5.1)
        c.close_after_flush = true;
        c.in.clear();
        return true;
      }
      if (opcode == 0x9) {
        OutFrame pong;
        pong.head = frame_header(0xA, payload.size()) + payload;
        enqueue(c, std::move(pong));
      } else if (opcode != 0xA) {
        return fail(1002, "unknown control opcode");
      }
      continue;
    }
    if (opcode == 0x0) {
      if (c.message_opcode == 0) return fail(1002, "continuation without a message");
      if (c.message.size() + payload.size() > options_.max_message_bytes) return fail(1009, "message too big");
      c.message += payload;
    } else if (opcode == 0x1 || opcode == 0x2) {
      if (c.message_opcode != 0) return fail(1002, "new message inside a fragmented one");
      c.message_opcode = opcode;
      c.message = std::move(payload);
    } else {
      return fail(1002, "unknown opcode");
    }
    if (fin) {
      events.push_back({c.message_opcode == 0x1 ? Event::kText : Event::kBinary, c.id, std::move(c.message)});
      c.message.clear();
      c.message_opcode = 0;
    }
  }
  c.in.erase(0, at);
  return true;
}

bool WebSocketServer::write_client(Client& c) {
  while (!c.out.empty()) {
    OutFrame& f = c.out.front();
    iovec parts[2];
    int count = 0;
    std::size_t skip = f.sent;
    if (skip < f.head.size()) {
      parts[count++] = {const_cast<char*>(f.head.data()) + skip, f.head.size() - skip};
      skip = 0;
    } else {
      skip -= f.head.size();
    }
    if (f.body && skip < f.body->size()) parts[count++] = {const_cast<char*>(f.body->data()) + skip, f.body->size() - skip};
    if (count == 0) {  // an empty frame cannot happen (a header is never empty), but be safe
      c.out_bytes -= f.size();
      c.out.pop_front();
      continue;
    }
    msghdr msg{};
    msg.msg_iov = parts;
    msg.msg_iovlen = static_cast<std::size_t>(count);
    const ssize_t n = ::sendmsg(c.fd, &msg, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno == EAGAIN || errno == EWOULDBLOCK;
    }
    f.sent += static_cast<std::size_t>(n);
    if (f.sent < f.size()) return true;  // the socket is full: POLLOUT brings us back
    c.out_bytes -= f.size();
    c.out.pop_front();
  }
  return true;
}

void WebSocketServer::drop_client(ClientId id, std::deque<Event>& events) {
  auto it = clients_.find(id);
  if (it == clients_.end()) return;
  ::close(it->second.fd);
  if (it->second.open) events.push_back({Event::kClose, id, {}});
  clients_.erase(it);
}

void WebSocketServer::dispatch(std::deque<Event>& events) {
  for (Event& e : events) {
    switch (e.kind) {
      case Event::kOpen:
        if (handlers_.on_open) handlers_.on_open(e.client);
        break;
      case Event::kText:
        if (handlers_.on_text) handlers_.on_text(e.client, e.data);
        break;
      case Event::kBinary:
        if (handlers_.on_binary) handlers_.on_binary(e.client, e.data);
        break;
      case Event::kClose:
        if (handlers_.on_close) handlers_.on_close(e.client);
        break;
    }
  }
}

}  // namespace tether::foxglove
