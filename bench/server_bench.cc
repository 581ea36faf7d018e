// The collision server's cost per request, without the network (CollisionService::Handle on a
// joint-state datagram: decode, all 26 pairs, encode), with and without the monitor; and the
// protocol's own share (encode + decode of a joint state and a report).

#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "craneguard/environment/environment.h"
#include "craneguard/server/collision_service.h"

namespace craneguard {
namespace {

std::vector<uint8_t> JointDatagram(uint64_t sequence, const double* q) {
  protocol::JointState m;
  m.num_positions = 6;
  for (int i = 0; i < 6; ++i) m.q[static_cast<std::size_t>(i)] = q[i];
  protocol::Header h;
  h.sequence = sequence;
  h.session = 1;
  std::vector<uint8_t> d(256);
  d.resize(protocol::EncodeJointState(h, m, d.data(), d.size()));
  return d;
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
  uint64_t sequence = 0;
  for (auto _ : state) {
    state.PauseTiming();
    const auto d = JointDatagram(++sequence, near ? q_near : q_far);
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

}  // namespace
}  // namespace craneguard

BENCHMARK_MAIN();
