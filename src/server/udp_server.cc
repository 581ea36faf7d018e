#include "craneguard/server/udp_server.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "craneguard/common/error.h"
#include "craneguard/environment/environment.h"

namespace craneguard {

UdpServer::UdpServer(CollisionService* service, const std::string& address, int port)
    : service_(service), address_(address), in_(protocol::kMaxDatagram + 1), out_(protocol::kMaxDatagram) {
  const std::string where = address + ":" + std::to_string(port);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  if (inet_pton(AF_INET, address.c_str(), &a.sin_addr) != 1) throw LoadError(where, "not an IPv4 address");
  socket_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (socket_ < 0) throw LoadError(where, std::string("cannot create a UDP socket: ") + std::strerror(errno));
  // Room for bursts: a client may send a whole scan's chunks back to back.
  const int buffer = 8 << 20;
  ::setsockopt(socket_, SOL_SOCKET, SO_RCVBUF, &buffer, sizeof buffer);
  ::setsockopt(socket_, SOL_SOCKET, SO_SNDBUF, &buffer, sizeof buffer);
  // No SO_REUSEADDR or SO_REUSEPORT: the bind is exclusive, so no second process (privileged or
  // not) can bind the same port beside the server and take its traffic.
  if (::bind(socket_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    const int e = errno;
    ::close(socket_);
    if (e == EADDRINUSE) throw LoadError(where, "cannot bind: the port is in use (another server, or another program, holds it)");
    throw LoadError(where, std::string("cannot bind: ") + std::strerror(e));
  }
  socklen_t len = sizeof a;
  ::getsockname(socket_, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
}

UdpServer::~UdpServer() {
  if (socket_ >= 0) ::close(socket_);
}

void UdpServer::Run() {
  pollfd p{socket_, POLLIN, 0};
  while (!stop_.load()) {
    // A short poll so Stop() takes effect promptly without a wake-up pipe.
    const int ready = ::poll(&p, 1, 50);
    if (ready <= 0) continue;
    for (;;) {
      sockaddr_in from{};
      socklen_t from_len = sizeof from;
      // MSG_TRUNC returns the datagram's true size, so an oversized one is seen as such.
      const ssize_t n =
          ::recvfrom(socket_, in_.data(), in_.size(), MSG_DONTWAIT | MSG_TRUNC, reinterpret_cast<sockaddr*>(&from), &from_len);
      if (n < 0) break;  // EAGAIN: drained
      const std::size_t size = std::min(static_cast<std::size_t>(n), in_.size());
      const double now = SteadySeconds();
      const uint64_t sender = (static_cast<uint64_t>(ntohl(from.sin_addr.s_addr)) << 16) | ntohs(from.sin_port);
      const std::size_t reply = service_->Handle(in_.data(), size, sender, now, out_.data(), out_.size());
      if (reply > 0 &&
          ::sendto(socket_, out_.data(), reply, 0, reinterpret_cast<sockaddr*>(&from), from_len) != static_cast<ssize_t>(reply))
        service_->CountSendError();
      if (stop_.load()) break;
    }
  }
}

}  // namespace craneguard
