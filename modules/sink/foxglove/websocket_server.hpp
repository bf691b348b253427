// A small RFC 6455 WebSocket server on POSIX sockets, for sink/foxglove: the HTTP upgrade
// handshake with subprotocol negotiation, text and binary messages (fragmented and masked client
// frames reassembled), ping/pong, the closing handshake, and any number of clients.
//
// Threading: one server thread (poll) owned by the server reads, writes and calls the handlers;
// send_*() and close() may be called from any thread and only enqueue (the server thread is woken
// through a pipe). Handlers run on the server thread, with no lock held: they may call send_*().
//
// Backpressure: each client has a bounded queue. A message enqueued as droppable (a scan) makes
// room by dropping that client's oldest droppable messages not yet on the wire, or is dropped
// itself: a slow client loses old scans and never blocks the caller. A client whose queue grows
// past `max_queue_bytes` * 4 with messages that may not be dropped is disconnected.
#pragma once

#include "base64.hpp"  // modules/common/foxglove

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace tether::foxglove {

using ClientId = std::uint64_t;

struct WebSocketOptions {
  std::string host = "127.0.0.1";               ///< address to listen on (numeric IPv4/IPv6 or a name)
  int port = 8765;                              ///< 0: any free port (see WebSocketServer::port())
  std::string subprotocol;                      ///< required of clients that ask for subprotocols; "" = none
  std::size_t max_queue_bytes = 64u << 20;      ///< per client [bytes]: droppable messages make room beyond it
  std::size_t max_message_bytes = 16u << 20;    ///< largest client message [bytes] (closed with 1009 beyond)
  std::size_t max_handshake_bytes = 16u << 10;  ///< largest HTTP upgrade request [bytes]
  double handshake_timeout_s = 10.0;            ///< a connection not upgraded by then is closed [s]
};

struct WebSocketHandlers {
  std::function<void(ClientId)> on_open;                        ///< handshake done
  std::function<void(ClientId, const std::string&)> on_text;    ///< a whole text message
  std::function<void(ClientId, const std::string&)> on_binary;  ///< a whole binary message
  std::function<void(ClientId)> on_close;                       ///< gone (after on_open only)
};

/// Sec-WebSocket-Accept for a Sec-WebSocket-Key: base64(SHA-1(key + RFC 6455's GUID)).
std::string websocket_accept_key(const std::string& key);

struct WebSocketClientStats {
  std::size_t queued_bytes = 0;  ///< bytes waiting to be written
  std::size_t queued = 0;        ///< messages waiting (or being written)
  std::uint64_t dropped = 0;     ///< droppable messages dropped so far
};

class WebSocketServer {
 public:
  WebSocketServer(WebSocketOptions options, WebSocketHandlers handlers);
  ~WebSocketServer();  ///< stop()s
  WebSocketServer(const WebSocketServer&) = delete;
  WebSocketServer& operator=(const WebSocketServer&) = delete;

  /// Binds, listens and starts the server thread. The error says what failed with host:port.
  bool start(std::string* error);
  /// The port listened on (the one the kernel picked for port 0); 0 before start().
  int port() const { return port_; }
  /// Sends a close frame (1001, going away) to every client, waits up to `flush_timeout_s` for the
  /// queues to drain, then closes every socket and joins the thread.
  void stop(double flush_timeout_s = 1.0);

  /// Enqueue one text message; false if the client is gone or closing.
  bool send_text(ClientId client, std::string text);
  /// Enqueue one binary message made of `prefix` then `*body` (the body is shared, not copied).
  bool send_binary(ClientId client, std::string prefix, std::shared_ptr<const std::string> body, bool droppable);
  /// Starts the closing handshake with `code` (1000 normal, ...).
  void close(ClientId client, std::uint16_t code = 1000, const std::string& reason = "");

  /// Clients whose handshake is done and that are not closing.
  std::size_t num_clients() const;
  /// True when no client has anything left to write.
  bool all_flushed() const;
  WebSocketClientStats stats(ClientId client) const;

 private:
  struct OutFrame {
    std::string head;                         ///< frame header (+ the message's prefix)
    std::shared_ptr<const std::string> body;  ///< may be null
    std::size_t sent = 0;                     ///< bytes of head + body already written
    bool droppable = false;
    std::size_t size() const { return head.size() + (body ? body->size() : 0); }
  };
  struct Client {
    int fd = -1;
    ClientId id = 0;
    bool open = false;     ///< handshake done
    bool closing = false;  ///< close frame queued: nothing else is sent
    bool close_after_flush = false;
    bool kill = false;                               ///< stalled: hung up by the server thread
    std::chrono::steady_clock::time_point accepted;  ///< for the handshake's timeout
    std::string in;                                  ///< bytes read, not yet parsed
    int message_opcode = 0;                          ///< 1/2 while a fragmented message is being assembled, else 0
    std::string message;                             ///< the fragments so far
    std::deque<OutFrame> out;
    std::size_t out_bytes = 0;
    std::uint64_t dropped = 0;
  };
  struct Event {  ///< a handler call collected under the lock, made after it
    enum Kind { kOpen, kText, kBinary, kClose } kind;
    ClientId client;
    std::string data;
  };

  void run();
  void wake();
  void accept_clients();
  /// Reads what is there and parses it; false: drop the connection now.
  bool read_client(Client& c, std::deque<Event>& events);
  bool handshake(Client& c, std::deque<Event>& events);
  bool parse_frames(Client& c, std::deque<Event>& events);
  /// Writes what the socket takes; false: drop the connection now.
  bool write_client(Client& c);
  void enqueue(Client& c, OutFrame frame);
  void queue_close(Client& c, std::uint16_t code, const std::string& reason);
  void drop_client(ClientId id, std::deque<Event>& events);
  void dispatch(std::deque<Event>& events);

  WebSocketOptions options_;
  WebSocketHandlers handlers_;
  int listen_fd_ = -1;
  int wake_fds_[2] = {-1, -1};
  int port_ = 0;
  std::atomic<bool> stopping_{false};
  std::thread thread_;
  mutable std::mutex mutex_;
  std::map<ClientId, Client> clients_;
  ClientId next_id_ = 1;
};

}  // namespace tether::foxglove
