#include "io/udp.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace comocap::io {
namespace {

constexpr int kBatch = 64;              // datagrams per recvmmsg call
constexpr size_t kBufferBytes = 65536;  // larger than any valid datagram (kMaxDatagramBytes)
constexpr int kPollMs = 20;             // how often the thread looks at its stop flag

Status resolve(const Endpoint& e, bool passive, addrinfo** out) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  hints.ai_flags = AI_NUMERICSERV | (passive ? AI_PASSIVE : 0);
  const std::string port = std::to_string(e.port);
  const int rc = ::getaddrinfo(e.host.empty() ? nullptr : e.host.c_str(), port.c_str(), &hints, out);
  if (rc != 0) {
    return {COMOCAP_ERROR_ADDRESS, "udp://" + e.host + ":" + port + ": cannot resolve: " + gai_strerror(rc)};
  }
  return Status::ok();
}

}  // namespace

Status parse_udp_url(const std::string& url, Endpoint* out) {
  const std::string scheme = "udp://";
  if (url.compare(0, scheme.size(), scheme) != 0) {
    return {COMOCAP_ERROR_ADDRESS, "\"" + url + "\": expected udp://HOST:PORT"};
  }
  std::string rest = url.substr(scheme.size());
  std::string host, port;
  if (!rest.empty() && rest[0] == '[') {
    const size_t close = rest.find(']');
    if (close == std::string::npos || close + 1 >= rest.size() || rest[close + 1] != ':') {
      return {COMOCAP_ERROR_ADDRESS, "\"" + url + "\": expected udp://[IPV6]:PORT"};
    }
    host = rest.substr(1, close - 1);
    port = rest.substr(close + 2);
  } else {
    const size_t colon = rest.rfind(':');
    if (colon == std::string::npos || rest.find(':') != colon) {
      return {COMOCAP_ERROR_ADDRESS, "\"" + url + "\": expected udp://HOST:PORT (IPv6 in brackets)"};
    }
    host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
  }
  if (host.empty()) return {COMOCAP_ERROR_ADDRESS, "\"" + url + "\": no host"};
  if (port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos ||
      std::stoul(port) > 65535) {
    return {COMOCAP_ERROR_ADDRESS, "\"" + url + "\": the port must be a number in [0, 65535]"};
  }
  out->host = host;
  out->port = static_cast<uint16_t>(std::stoul(port));
  return Status::ok();
}

Status UdpReceiver::create(const Endpoint& where, Ingest* ingest, std::unique_ptr<UdpReceiver>* out) {
  addrinfo* ai = nullptr;
  COMOCAP_RETURN_IF_ERROR(resolve(where, true, &ai));
  const std::string name = "udp://" + where.host + ":" + std::to_string(where.port);
  int fd = -1;
  std::string why = "no address";
  for (addrinfo* a = ai; a; a = a->ai_next) {
    fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) {
      why = std::strerror(errno);
      continue;
    }
    if (a->ai_family == AF_INET6) {
      const int v6only = 1;  // the address named, not the IPv4 one mapped onto it
      ::setsockopt(fd, IPPROTO_IPV6, IPV6_V6ONLY, &v6only, sizeof v6only);
    }
    if (::bind(fd, a->ai_addr, a->ai_addrlen) == 0) break;
    why = std::strerror(errno);
    ::close(fd);
    fd = -1;
  }
  ::freeaddrinfo(ai);
  if (fd < 0) return {COMOCAP_ERROR_NETWORK, name + ": cannot bind: " + why};
  // A large receive buffer absorbs bursts while the thread is descheduled (the kernel caps it).
  // (SO_RCVBUFFORCE passes the system limit when the process may; otherwise the kernel caps it.)
  const int want = 8 << 20;
  if (::setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &want, sizeof want) != 0) {
    ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &want, sizeof want);
  }
  const int on = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on);
  ::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on);
  sockaddr_storage bound{};
  socklen_t len = sizeof bound;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &len);
  std::unique_ptr<UdpReceiver> r(new UdpReceiver());
  r->fd_ = fd;
  r->ingest_ = ingest;
  r->port_ = ntohs(bound.ss_family == AF_INET6 ? reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port
                                               : reinterpret_cast<sockaddr_in*>(&bound)->sin_port);
  r->thread_ = std::thread([p = r.get()] { p->run(); });
  *out = std::move(r);
  return Status::ok();
}

UdpReceiver::~UdpReceiver() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  if (fd_ >= 0) ::close(fd_);
}

int UdpReceiver::receive_buffer_bytes() const {
  int size = 0;
  socklen_t len = sizeof size;
  ::getsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &size, &len);
  return size;
}

uint64_t UdpReceiver::kernel_drops() const { return kernel_drops_.load(std::memory_order_relaxed); }

void UdpReceiver::run() {
  // Every buffer is allocated once, here, before the loop.
  std::vector<unsigned char> storage(kBatch * kBufferBytes);
  std::vector<mmsghdr> msgs(kBatch);
  std::vector<iovec> iov(kBatch);
  constexpr size_t kControlBytes = CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(uint32_t));
  std::vector<unsigned char> control(kBatch * kControlBytes);
  while (!stop_.load(std::memory_order_relaxed)) {
    pollfd pfd{fd_, POLLIN, 0};
    const int ready = ::poll(&pfd, 1, kPollMs);
    if (ready <= 0) continue;
    for (int i = 0; i < kBatch; ++i) {
      iov[i] = {storage.data() + i * kBufferBytes, kBufferBytes};
      msgs[i].msg_hdr = msghdr{};
      msgs[i].msg_hdr.msg_iov = &iov[i];
      msgs[i].msg_hdr.msg_iovlen = 1;
      msgs[i].msg_hdr.msg_control = control.data() + i * kControlBytes;
      msgs[i].msg_hdr.msg_controllen = kControlBytes;
      msgs[i].msg_len = 0;
    }
    const int n = ::recvmmsg(fd_, msgs.data(), kBatch, MSG_DONTWAIT, nullptr);
    if (n <= 0) continue;
    const int64_t fallback = realtime_ns();
    for (int i = 0; i < n; ++i) {
      int64_t arrival = fallback;
      for (cmsghdr* c = CMSG_FIRSTHDR(&msgs[i].msg_hdr); c; c = CMSG_NXTHDR(&msgs[i].msg_hdr, c)) {
        if (c->cmsg_level != SOL_SOCKET) continue;
        if (c->cmsg_type == SCM_TIMESTAMPNS) {
          timespec ts;
          std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
          arrival = static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
        } else if (c->cmsg_type == SO_RXQ_OVFL) {
          uint32_t drops;
          std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
          kernel_drops_.store(drops, std::memory_order_relaxed);
        }
      }
      if (msgs[i].msg_hdr.msg_flags & MSG_TRUNC) {
        ingest_->offer_oversized();
        continue;
      }
      ingest_->offer_datagram(storage.data() + i * kBufferBytes, msgs[i].msg_len, arrival);
    }
  }
}

Status UdpSender::create(const Endpoint& to, std::unique_ptr<UdpSender>* out) {
  addrinfo* ai = nullptr;
  COMOCAP_RETURN_IF_ERROR(resolve(to, false, &ai));
  int fd = -1;
  std::string why = "no address";
  for (addrinfo* a = ai; a; a = a->ai_next) {
    fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) {
      why = std::strerror(errno);
      continue;
    }
    if (::connect(fd, a->ai_addr, a->ai_addrlen) == 0) break;
    why = std::strerror(errno);
    ::close(fd);
    fd = -1;
  }
  ::freeaddrinfo(ai);
  if (fd < 0) {
    return {COMOCAP_ERROR_NETWORK, "udp://" + to.host + ":" + std::to_string(to.port) + ": " + why};
  }
  std::unique_ptr<UdpSender> s(new UdpSender());
  s->fd_ = fd;
  *out = std::move(s);
  return Status::ok();
}

UdpSender::~UdpSender() {
  if (fd_ >= 0) ::close(fd_);
}

bool UdpSender::send(const void* data, size_t size) {
  for (;;) {
    const ssize_t n = ::send(fd_, data, size, 0);
    if (n == static_cast<ssize_t>(size)) return true;
    if (n < 0 && errno == EINTR) continue;
    // An earlier datagram met no listener (ICMP port unreachable): this one was not sent yet.
    if (n < 0 && errno == ECONNREFUSED) continue;
    if (n < 0 && (errno == ENOBUFS || errno == EAGAIN)) {
      ::usleep(50);  // the local queue is full: wait for it rather than lose the datagram
      continue;
    }
    last_error_ = n < 0 ? std::strerror(errno) : "short send";
    return false;
  }
}

}  // namespace comocap::io
