// The collision server's cost per request, without the network (CollisionService::Handle on a
// joint-state datagram: MAC check, decode, all 26 pairs, encode, MAC), with and without the
// monitor; and the protocol's own share (encode + decode of a report; sealing and verifying one).

#include <benchmark/benchmark.h>

#include <array>
#include <memory>
#include <vector>

#include "craneguard/environment/environment.h"
#include "craneguard/server/collision_service.h"
#include "craneguard/server/message_auth.h"

namespace craneguard {
namespace {

// A joint state from the config's first client (the crane), sealed under its key.
std::vector<uint8_t> JointDatagram(const ClientKey& key, uint32_t server_session, uint64_t sequence, const double* q) {
  protocol::JointState m;
  m.num_positions = 6;
  for (int i = 0; i < 6; ++i) m.q[static_cast<std::size_t>(i)] = q[i];
  protocol::Header h;
  h.sequence = sequence;
  h.session = 1;
  h.key_id = key.id;
  h.peer_session = server_session;
  std::vector<uint8_t> d(256);
  d.resize(protocol::EncodeJointState(h, m, d.data(), d.size()));
  auth::Seal(key, d.data(), d.size());
  return d;
}

// The service's session: the challenge that answers a first contact carries it.
uint32_t ServerSession(CollisionService* service, const ClientKey& key) {
  const double q[6] = {};
  const auto d = JointDatagram(key, 0, 1, q);
  std::vector<uint8_t> reply(protocol::kMaxDatagram);
  const std::size_t n = service->Handle(d.data(), d.size(), 1, SteadySeconds(), reply.data(), reply.size());
  protocol::Header h;
  protocol::DecodeHeader(reply.data(), n, &h);
  return h.session;
}

void BM_HandleJointState(benchmark::State& state, bool monitor, bool near) {
  ServerConfig config = ServerConfig::Load(CRANEGUARD_SOURCE_DIR "/configs/paper_server.yaml");
  config.monitor.enabled = monitor;
  CollisionService service(config);
  service.set_log([](void*, const char*) {}, nullptr);
  // Near: the grabber over the obstacle's corner (many pairs within margin); far: the start pose.
  const double q_near[6] = {0, 0.433, -0.756, 0.745, -0.323, 0};
  const double q_far[6] = {0.631, 0.675, -1.351, 0.098, -0.676, 0};
  std::vector<uint8_t> reply(protocol::kMaxDatagram);
  const ClientKey& key = config.clients.at(0).key;
  const uint32_t server_session = ServerSession(&service, key);
  uint64_t sequence = 1;
  for (auto _ : state) {
    state.PauseTiming();
    const auto d = JointDatagram(key, server_session, ++sequence, near ? q_near : q_far);
    state.ResumeTiming();
    benchmark::DoNotOptimize(service.Handle(d.data(), d.size(), 1, SteadySeconds(), reply.data(), reply.size()));
  }
}
BENCHMARK_CAPTURE(BM_HandleJointState, far, false, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_HandleJointState, near, false, true)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_HandleJointState, far_with_monitor, true, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_HandleJointState, near_with_monitor, true, true)->Unit(benchmark::kMicrosecond);

void BM_ReportEncodeDecode(benchmark::State& state) {
  auto report = std::make_unique<protocol::DistanceReport>();
  report->num_pairs = 26;
  auto back = std::make_unique<protocol::DistanceReport>();
  std::vector<uint8_t> d(protocol::kMaxDatagram);
  protocol::Header h;
  h.type = protocol::MessageType::kDistanceReport;
  for (auto _ : state) {
    const std::size_t n = protocol::EncodeDistanceReport(h, *report, d.data(), d.size());
    protocol::Header in;
    protocol::DecodeHeader(d.data(), n, &in);
    benchmark::DoNotOptimize(protocol::DecodeDistanceReport(d.data() + protocol::kHeaderSize, in.payload_size, back.get()));
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * 2384);
}
BENCHMARK(BM_ReportEncodeDecode);

// The MAC's share of a report's cost: sealing it (server) and verifying it (client), 2424 bytes.
void BM_ReportSealVerify(benchmark::State& state) {
  auto report = std::make_unique<protocol::DistanceReport>();
  report->num_pairs = 26;
  std::vector<uint8_t> d(protocol::kMaxDatagram);
  protocol::Header h;
  h.key_id = 1;
  const std::size_t n = protocol::EncodeDistanceReport(h, *report, d.data(), d.size());
  std::array<uint8_t, kKeySize> bytes{};
  bytes.fill(7);
  const ClientKey key = MakeClientKey(1, bytes.data(), bytes.size());
  for (auto _ : state) {
    auth::Seal(key, d.data(), n);
    benchmark::DoNotOptimize(auth::Verify(key, d.data(), n));
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(n));
}
BENCHMARK(BM_ReportSealVerify)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace craneguard

BENCHMARK_MAIN();
