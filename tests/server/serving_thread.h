#pragma once
// A UdpServer running on its own thread for the length of a scope: stopped and joined on every
// path out of it (a failed ASSERT, an exception), so a failing test reports itself instead of
// dying in std::terminate on a joinable thread.

#include <thread>

#include "craneguard/server/udp_server.h"

namespace craneguard::test {

class ServingThread {
 public:
  explicit ServingThread(UdpServer* server) : server_(server), thread_([server] { server->Run(); }) {}
  ~ServingThread() {
    server_->Stop();
    thread_.join();
  }
  ServingThread(const ServingThread&) = delete;
  ServingThread& operator=(const ServingThread&) = delete;

 private:
  UdpServer* server_;
  std::thread thread_;
};

}  // namespace craneguard::test
