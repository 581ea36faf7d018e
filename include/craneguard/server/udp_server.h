#pragma once
/// @file
/// The collision server's UDP front end: one socket, one thread that receives a datagram, lets
/// the CollisionService answer it and sends the reply back to the sender.

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "craneguard/server/collision_service.h"

namespace craneguard {

class UdpServer {
 public:
  /// Binds `address:port` (port 0: a free one). @throws LoadError naming the address.
  UdpServer(CollisionService* service, const std::string& address, int port);
  ~UdpServer();
  UdpServer(const UdpServer&) = delete;
  UdpServer& operator=(const UdpServer&) = delete;

  /// Serves until Stop() (from another thread or a signal handler). Returns normally.
  void Run();
  /// Async-signal-safe.
  void Stop() { stop_.store(true); }

  int port() const { return port_; }
  const std::string& address() const { return address_; }

 private:
  CollisionService* service_;
  std::string address_;
  int port_ = 0;
  int socket_ = -1;
  std::atomic<bool> stop_{false};
  std::vector<uint8_t> in_, out_;
};

}  // namespace craneguard
