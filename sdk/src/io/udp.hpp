// UDP transport: a receiver thread that feeds an Ingest, and a sender. IPv4 and IPv6, any address
// the user names (numeric or a host name); port 0 binds an ephemeral port (see local_port()).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "core/status.hpp"
#include "io/ingest.hpp"

namespace comocap::io {

struct Endpoint {
  std::string host;  // without brackets
  uint16_t port = 0;
};

// "udp://HOST:PORT", "udp://[V6ADDR]:PORT". ADDRESS on anything else.
Status parse_udp_url(const std::string& url, Endpoint* out);

class UdpReceiver {
 public:
  // Binds and starts the receiving thread. The ingest must outlive the receiver.
  static Status create(const Endpoint& where, Ingest* ingest, std::unique_ptr<UdpReceiver>* out);
  ~UdpReceiver();  // stops and joins the thread (within ~20 ms)
  uint16_t local_port() const { return port_; }
  uint64_t kernel_drops() const;
  int receive_buffer_bytes() const;  // as the kernel granted it  // datagrams the socket buffer dropped (SO_RXQ_OVFL), if reported

 private:
  UdpReceiver() = default;
  void run();
  int fd_ = -1;
  uint16_t port_ = 0;
  Ingest* ingest_ = nullptr;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> kernel_drops_{0};
  std::thread thread_;
};

class UdpSender {
 public:
  static Status create(const Endpoint& to, std::unique_ptr<UdpSender>* out);
  ~UdpSender();
  // Sends one datagram; false on a socket error (the message is in last_error()).
  bool send(const void* data, size_t size);
  const std::string& last_error() const { return last_error_; }

 private:
  UdpSender() = default;
  int fd_ = -1;
  std::string last_error_;
};

}  // namespace comocap::io
