#include "craneguard/client/server_client.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <limits>
#include <cstring>
#include <random>
#include <vector>

#include "craneguard/common/error.h"

namespace craneguard {

using protocol::MessageType;

uint64_t SteadyNanoseconds() noexcept {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count());
}

namespace {
std::chrono::steady_clock::time_point After(double seconds) {
  return std::chrono::steady_clock::now() +
         std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(seconds));
}
}  // namespace

ClientOptions ParseServerAddress(const std::string& text) {
  ClientOptions o;
  const auto colon = text.rfind(':');
  if (colon == std::string::npos) throw LoadError(text, "expected host:port, e.g. 127.0.0.1:47800");
  o.address = text.substr(0, colon);
  char* end = nullptr;
  const long port = std::strtol(text.c_str() + colon + 1, &end, 10);
  if (*end != '\0' || port < 1 || port > 65535) throw LoadError(text, "the port must be a number in [1, 65535]");
  o.port = static_cast<int>(port);
  return o;
}

ServerClient::ServerClient(const ClientOptions& options) : options_(options) {
  const std::string where = options.address + ":" + std::to_string(options.port);
  if (!(options.timeout > 0)) throw LoadError(where, "the timeout must be > 0 s");
  if (!options.key.valid()) throw LoadError(where, "no client key: the server answers only datagrams MACed under a key it knows");
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(options.port));
  if (inet_pton(AF_INET, options.address.c_str(), &a.sin_addr) != 1) throw LoadError(where, "not an IPv4 address");
  socket_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (socket_ < 0) throw LoadError(where, std::string("cannot create a UDP socket: ") + std::strerror(errno));
  const int buffer = 4 << 20;
  ::setsockopt(socket_, SOL_SOCKET, SO_RCVBUF, &buffer, sizeof buffer);
  // connect() fixes the peer: the kernel drops datagrams from anyone else.
  if (::connect(socket_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    const int e = errno;
    ::close(socket_);
    throw LoadError(where, std::string("cannot address the server: ") + std::strerror(e));
  }
  std::random_device rd;
  session_ = static_cast<uint32_t>(rd()) | 1u;
}

ServerClient::~ServerClient() {
  if (socket_ >= 0) ::close(socket_);
}

protocol::Header ServerClient::NextHeader(MessageType type) noexcept {
  protocol::Header h;
  h.type = type;
  h.session = session_;
  h.sequence = ++sequence_;
  h.key_id = options_.key.id;
  h.peer_session = server_session_;
  return h;
}

bool ServerClient::SendRaw(const uint8_t* data, std::size_t size) noexcept {
  return ::send(socket_, data, size, 0) == static_cast<ssize_t>(size);
}

bool ServerClient::SendSealed(uint8_t* data, std::size_t size) noexcept {
  return size > 0 && auth::Seal(options_.key, data, size) && SendRaw(data, size);
}

ServerClient::Awaited ServerClient::Await(MessageType type, uint64_t sequence, std::chrono::steady_clock::time_point deadline,
                                          const uint8_t** payload, std::size_t* size) noexcept {
  for (;;) {
    const double left = std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) return Awaited::kTimeout;
    pollfd p{socket_, POLLIN, 0};
    const int ready = ::poll(&p, 1, std::max(1, static_cast<int>(std::ceil(left * 1e3))));
    if (ready <= 0) {
      if (ready < 0 && errno == EINTR) continue;
      if (std::chrono::steady_clock::now() >= deadline) return Awaited::kTimeout;
      continue;
    }
    const ssize_t n = ::recv(socket_, in_, sizeof in_, MSG_DONTWAIT);
    if (n < 0) {
      // ECONNREFUSED: nobody listens (the server is down). Keep waiting out the timeout so a
      // caller's cycle timing does not change with the kind of failure.
      continue;
    }
    protocol::Header h;
    // Only the server holding this client's key can make a reply that passes: under our key id,
    // MACed, naming this client run's session (an answer recorded from an earlier run fails).
    if (protocol::DecodeHeader(in_, static_cast<std::size_t>(n), &h) != protocol::Reject::kNone || h.key_id != options_.key.id ||
        h.peer_session != session_ || !auth::Verify(options_.key, in_, static_cast<std::size_t>(n)) || h.payload_size < 8) {
      ++discarded_;
      continue;
    }
    // Every reply but the ack starts with the sequence number of the request it answers.
    uint64_t answers = 0;
    for (int i = 0; i < 8; ++i) answers |= static_cast<uint64_t>(in_[protocol::kHeaderSize + i]) << (8 * i);
    if (h.type == MessageType::kSessionChallenge) {
      protocol::SessionChallenge c;
      if (protocol::DecodeSessionChallenge(in_ + protocol::kHeaderSize, h.payload_size, &c) != protocol::Reject::kNone) {
        ++discarded_;
        continue;
      }
      // Authentic and for this client run: adopted even when it answers an earlier request that
      // timed out (a slow server), so the client does not stay a stranger to it.
      server_session_ = h.session;
      sequence_ = std::max(sequence_, c.last_sequence);
      ++challenges_;
      if (answers != sequence) continue;
      return Awaited::kChallenged;
    }
    if (h.type != type || (type != MessageType::kEnvironmentAck && answers != sequence)) {
      ++discarded_;  // a late answer to an earlier request
      continue;
    }
    server_session_ = h.session;
    *payload = in_ + protocol::kHeaderSize;
    *size = h.payload_size;
    return Awaited::kAnswer;
  }
}

template <typename Encode>
uint32_t ServerClient::Exchange(MessageType type, Encode encode, protocol::DistanceReport* report) noexcept {
  const auto deadline = After(options_.timeout);
  // Twice at most: a challenge (the server's first contact or restart) is answered at once.
  for (int attempt = 0; attempt < 2; ++attempt) {
    const protocol::Header h = NextHeader(type);
    if (!SendSealed(out_, encode(h))) break;
    const uint8_t* payload = nullptr;
    std::size_t size = 0;
    Awaited got;
    while ((got = Await(MessageType::kDistanceReport, h.sequence, deadline, &payload, &size)) == Awaited::kAnswer) {
      if (protocol::DecodeDistanceReport(payload, size, report) == protocol::Reject::kNone) {
        last_round_trip_ = static_cast<double>(SteadyNanoseconds() - report->request_send_time_ns) * 1e-9;
        return report->flags;
      }
      ++discarded_;
    }
    if (got == Awaited::kTimeout) break;
  }
  ++timeouts_;
  report->num_pairs = 0;
  report->flags = protocol::kLostServer;
  return protocol::kLostServer;
}

uint32_t ServerClient::Query(const Eigen::Ref<const Eigen::VectorXd>& q, double sample_age, protocol::DistanceReport* report) noexcept {
  report->num_pairs = 0;
  report->flags = protocol::kLostServer;
  if (q.size() > protocol::kMaxPositions) return protocol::kInvalidJoints;
  joint_.sample_age = sample_age;
  joint_.num_positions = static_cast<uint16_t>(q.size());
  for (Eigen::Index i = 0; i < q.size(); ++i) joint_.q[static_cast<std::size_t>(i)] = q[i];
  return Exchange(MessageType::kJointState,
                  [&](const protocol::Header& h) {
                    joint_.send_time_ns = SteadyNanoseconds();
                    return protocol::EncodeJointState(h, joint_, out_, sizeof out_);
                  },
                  report);
}

uint32_t ServerClient::RequestReport(protocol::DistanceReport* report) noexcept {
  return Exchange(MessageType::kReportRequest,
                  [&](const protocol::Header& h) { return protocol::EncodeTimeRequest(h, {SteadyNanoseconds()}, out_, sizeof out_); },
                  report);
}

bool ServerClient::GetStatus(protocol::StatusReply* status) noexcept {
  // A status reply is larger than a report and not time critical: allow a longer wait.
  const auto deadline = After(std::max(options_.timeout, 0.2));
  for (int attempt = 0; attempt < 2; ++attempt) {
    const protocol::Header h = NextHeader(MessageType::kStatusRequest);
    if (!SendSealed(out_, protocol::EncodeTimeRequest(h, {SteadyNanoseconds()}, out_, sizeof out_))) break;
    const uint8_t* payload = nullptr;
    std::size_t size = 0;
    Awaited got;
    while ((got = Await(MessageType::kStatusReply, h.sequence, deadline, &payload, &size)) == Awaited::kAnswer)
      if (protocol::DecodeStatusReply(payload, size, status) == protocol::Reject::kNone) return true;
    if (got == Awaited::kTimeout) break;
  }
  ++timeouts_;
  return false;
}

protocol::AckState ServerClient::SendEnvironment(const PointCloud& points_W, const Eigen::Vector3d& origin_W, protocol::ChunkMode mode,
                                                 int points_per_chunk, double timeout) {
  CG_THROW_UNLESS(points_per_chunk >= 1 && points_per_chunk <= protocol::kMaxChunkPoints,
                  "points_per_chunk must be in [1, " + std::to_string(protocol::kMaxChunkPoints) + "]");
  const std::size_t total = points_W.size();
  CG_THROW_UNLESS(total > 0, "the scan to send has no points");
  std::vector<ChunkSpec> chunks;
  for (std::size_t first = 0; first < total; first += static_cast<std::size_t>(points_per_chunk)) {
    ChunkSpec c;
    c.origin_W = origin_W;
    c.xyz = points_W.points.data() + 3 * first;
    c.num_points = static_cast<uint32_t>(std::min<std::size_t>(static_cast<std::size_t>(points_per_chunk), total - first));
    chunks.push_back(c);
  }
  return SendChunks(chunks, mode, 0.0, timeout);
}

protocol::AckState ServerClient::SendScan(const Scan& scan, double sample_age, double free_range, double timeout) {
  CG_THROW_UNLESS(std::isfinite(sample_age) && sample_age >= 0, "the scan's sample age must be finite and not negative");
  // One chunk (or more, for a long line) per scan line and kind: a chunk has one origin.
  const std::size_t lines = scan.origins_W.size();
  std::vector<std::vector<float>> returns(lines), free_ends(lines);
  for (Eigen::Index i = 0; i < scan.points.points.cols(); ++i) {
    const auto line = static_cast<std::size_t>(scan.line[static_cast<std::size_t>(i)]);
    if (line >= lines) continue;
    const Eigen::Vector3d p = scan.points.PointInW(i);
    returns[line].insert(returns[line].end(), {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
  }
  const bool per_beam = scan.no_return_range_m.size() == scan.no_return_dir_W.size();
  for (std::size_t k = 0; k < scan.no_return_dir_W.size() && k < scan.no_return_line.size(); ++k) {
    const auto line = static_cast<std::size_t>(scan.no_return_line[k]);
    if (line >= lines) continue;
    double range = free_range;
    if (per_beam) range = std::min(range > 0 ? range : std::numeric_limits<double>::infinity(), static_cast<double>(scan.no_return_range_m[k]));
    if (!(range > 0) || !std::isfinite(range)) continue;
    const Eigen::Vector3d end = scan.origins_W[line] + range * scan.no_return_dir_W[k].cast<double>();
    free_ends[line].insert(free_ends[line].end(), {static_cast<float>(end.x()), static_cast<float>(end.y()), static_cast<float>(end.z())});
  }
  std::vector<ChunkSpec> chunks;
  for (std::size_t line = 0; line < lines; ++line) {
    for (const auto* list : {&returns[line], &free_ends[line]}) {
      const std::size_t n = list->size() / 3;
      for (std::size_t first = 0; first < n; first += static_cast<std::size_t>(protocol::kMaxChunkPoints)) {
        ChunkSpec c;
        c.origin_W = scan.origins_W[line];
        c.kind = list == &returns[line] ? protocol::ChunkKind::kReturns : protocol::ChunkKind::kFreeBeams;
        c.xyz = list->data() + 3 * first;
        c.num_points = static_cast<uint32_t>(std::min<std::size_t>(static_cast<std::size_t>(protocol::kMaxChunkPoints), n - first));
        chunks.push_back(c);
      }
    }
  }
  CG_THROW_UNLESS(!chunks.empty(), "the scan to send has no returns and no free beams");
  return SendChunks(chunks, protocol::ChunkMode::kMerge, sample_age, timeout);
}

protocol::AckState ServerClient::SendChunks(const std::vector<ChunkSpec>& chunks, protocol::ChunkMode mode, double sample_age, double timeout) {
  CG_THROW_UNLESS(chunks.size() <= 65535, "the scan needs more than 65535 chunks: use larger chunks");
  const auto started = std::chrono::steady_clock::now();
  protocol::EnvironmentChunk c;
  c.update_id = next_update_++;
  c.chunk_count = static_cast<uint16_t>(chunks.size());
  c.mode = mode;
  std::vector<uint8_t> acknowledged(chunks.size(), 0);
  protocol::AckState state = protocol::AckState::kReceiving;
  const auto deadline = started + std::chrono::duration<double>(timeout);
  // Send every chunk not yet acknowledged, collect the acks, repeat: lost datagrams are resent.
  while (std::chrono::steady_clock::now() < deadline) {
    for (std::size_t i = 0; i < chunks.size(); ++i) {
      if (acknowledged[i]) continue;
      c.chunk_index = static_cast<uint16_t>(i);
      c.num_points = chunks[i].num_points;
      c.kind = chunks[i].kind;
      for (int k = 0; k < 3; ++k) c.origin_W[static_cast<std::size_t>(k)] = chunks[i].origin_W[k];
      // The points' age when this chunk leaves: their age when handed over plus the time spent sending.
      c.sample_age = sample_age + std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      // Wait for this chunk's ack: the stop-and-wait keeps the server's receive buffer small. A
      // session challenge is answered by sending the chunk again at once.
      for (int attempt = 0; attempt < 2; ++attempt) {
        const protocol::Header h = NextHeader(MessageType::kEnvironmentChunk);
        SendSealed(out_, protocol::EncodeEnvironmentChunk(h, c, chunks[i].xyz, out_, sizeof out_));
        const uint8_t* payload = nullptr;
        std::size_t size = 0;
        protocol::EnvironmentAck ack;
        const auto wait_until = std::chrono::steady_clock::now() + std::chrono::milliseconds(200);
        Awaited got;
        while ((got = Await(MessageType::kEnvironmentAck, h.sequence, wait_until, &payload, &size)) == Awaited::kAnswer) {
          if (protocol::DecodeEnvironmentAck(payload, size, &ack) != protocol::Reject::kNone || ack.update_id != c.update_id) continue;
          state = ack.state;
          if (state == protocol::AckState::kQueued) return state;
          if (state == protocol::AckState::kRejected) return state;
          if (state == protocol::AckState::kBusy) {
            // The builder is still on the previous update: wait and repeat this chunk.
            ::usleep(5000);
            break;
          }
          acknowledged[i] = 1;
          break;
        }
        if (got != Awaited::kChallenged) break;
      }
    }
    if (std::all_of(acknowledged.begin(), acknowledged.end(), [](uint8_t a) { return a != 0; })) acknowledged.back() = 0;
  }
  return state;
}

}  // namespace craneguard
