#pragma once
/// @file
/// The collision server without its socket: it holds the collision world (and the monitor's),
/// answers each datagram with its reply, and merges environment updates on a builder thread
/// while queries continue. A scenario with a `perception:` section makes it keep a live map
/// (environment/live_map.h) of the scans streamed to it, the crane moving only through space
/// they observed free, and keep the people separation from what arrived in it. The UDP server (udp_server.h) feeds it; tests and the fuzzer can feed
/// it bytes directly.

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "craneguard/environment/environment.h"
#include "craneguard/environment/live_map.h"
#include "craneguard/geometry/box.h"
#include "craneguard/server/protocol.h"
#include "craneguard/server/server_config.h"
#include "craneguard/sim/people_separation.h"
#include "craneguard/world/collision_world.h"

namespace craneguard {

/// Where log lines go (one line, no newline). The default writes to stderr.
using LogSink = void (*)(void* context, const char* line);

class CollisionService {
 public:
  /// Loads the model, builds the environment (the scenario's scan or file; `scene` replaces the
  /// scenario's scene when given) and the worlds. @throws LoadError/ArgumentError.
  explicit CollisionService(const ServerConfig& config, const Scene* scene = nullptr);
  ~CollisionService();
  CollisionService(const CollisionService&) = delete;
  CollisionService& operator=(const CollisionService&) = delete;

  /// Handles one datagram from `sender` (an opaque id, e.g. address and port) received at
  /// steady-clock time `now` (s). Writes the reply, if any, into `reply` and returns its size
  /// (0: no reply). Never throws; a joint state is answered without heap allocation or locks.
  std::size_t Handle(const uint8_t* data, std::size_t size, uint64_t sender, double now, uint8_t* reply,
                     std::size_t capacity) noexcept;

  /// The status as a status request would return it now.
  void GetStatus(double now, protocol::StatusReply* out) noexcept;

  /// The front end could not send a reply.
  void CountSendError() noexcept { ++counters_[static_cast<std::size_t>(protocol::Counter::kSendErrors)]; }

  /// Where log lines go. Lines from the request path are queued and written by the builder
  /// thread (about every 20 ms) or by FlushLog, so the request path never blocks on output.
  void set_log(LogSink sink, void* context) {
    std::lock_guard<std::mutex> lock(log_mutex_);
    log_ = sink;
    log_context_ = context;
  }
  /// Writes the queued log lines now.
  void FlushLog() noexcept;

  const ServerConfig& config() const { return config_; }
  const RobotModel& model() const { return *model_; }
  /// The world the queries use now (replaced when an environment update is applied). Like
  /// environment_version(), only for the thread that calls Handle, or while nobody does; the
  /// counters may be read from any thread.
  const CollisionWorld& world() const;
  /// The environment version that world() was built from (the same threading rule).
  const EnvironmentModel& environment() const;
  uint64_t counter(protocol::Counter c) const { return counters_[static_cast<std::size_t>(c)].load(std::memory_order_relaxed); }
  uint64_t rejected(protocol::Reject r) const { return rejected_[static_cast<std::size_t>(r)].load(std::memory_order_relaxed); }
  uint32_t environment_version() const;
  /// True while an environment update is being built.
  bool building() const { return builder_state_.load() != kIdle; }
  /// The server keeps a live map of the scans sent to it (the scenario has `perception:`).
  bool live_map() const { return live_; }
  /// The separation kept from people, when one is (a live map with `people:` enabled).
  const SeparationTerms* separation() const { return separation_kept_ ? &separation_ : nullptr; }

 private:
  struct WorldSet;  // one environment version: the world, the monitor's world, the model
  struct ClientState {  // per configured client (its key)
    uint32_t session = 0;        // its session as last accepted (for the log)
    uint64_t last_sequence = 0;  // the highest sequence accepted under its key, across sessions
    double last_seen = -1;
  };
  enum BuilderState : int { kIdle = 0, kPending = 1, kBuilding = 2, kStop = 3 };

  std::size_t HandleJointState(const protocol::Header& h, const uint8_t* payload, double now, uint8_t* reply,
                               std::size_t capacity) noexcept;
  std::size_t HandleReportRequest(const protocol::Header& h, const uint8_t* payload, double now, uint8_t* reply,
                                  std::size_t capacity) noexcept;
  std::size_t HandleChunk(const protocol::Header& h, const uint8_t* payload, double now, uint8_t* reply,
                          std::size_t capacity) noexcept;
  std::size_t HandleStatus(const protocol::Header& h, const uint8_t* payload, double now, uint8_t* reply,
                           std::size_t capacity) noexcept;
  /// A report without pairs (no or invalid joints) answering the given request.
  void PairlessReport(double now, uint64_t request_sequence, uint64_t request_time_ns, uint32_t flags) noexcept;
  /// The header of a reply to `request`: this server's session and next sequence, MACed under
  /// the requester's key, naming the requester's session.
  protocol::Header ReplyHeader(const protocol::Header& request) noexcept;
  /// The configured client with this key id, or -1.
  int FindClient(uint32_t key_id) const noexcept;
  /// The first log_first of a kind, then one in log_every: a flood cannot flood the log.
  bool ShouldLog(uint64_t count) const noexcept;
  /// Runs the queries for q_ and fills report_; `request` identifies what it answers.
  void Query(double now, uint64_t request_sequence, uint64_t request_time_ns) noexcept;
  /// The monitor's share of the pairs this cycle against the primary's `results`: counts checks
  /// and disagreements, keeps disagreeing_ per pair (redundancy_monitor.cc).
  void CheckWithMonitor(WorldSet& set, const std::vector<PairResult>& results) noexcept;
  void Reject(protocol::Reject reason, uint64_t sender, const char* detail) noexcept;
  void AdoptBuiltWorld() noexcept;
  uint32_t CurrentFlags(double now) const noexcept;
  void Log(const char* format, ...) noexcept __attribute__((format(printf, 2, 3)));     // request path: queued
  void LogNow(const char* format, ...) noexcept __attribute__((format(printf, 2, 3)));  // other threads: written
  void Emit(const char* line) noexcept;
  void BuilderLoop(KinematicsData* kinematics);  // the thread's own, made before it starts
  std::unique_ptr<WorldSet> BuildWorldSet(std::shared_ptr<const EnvironmentModel> environment) const;
  /// The update being built as a scan: its returns, and (with `free_beams`) the ends of its
  /// free-beam chunks as no-return beams known free up to them.
  Scan BuiltScan(bool free_beams) const;
  /// Builder thread: merges the update into the live map and publishes the new world.
  void MergeIntoLiveMap(KinematicsData* kinematics);

  ServerConfig config_;
  std::shared_ptr<const RobotModel> model_;
  EnvironmentOptions environment_options_;
  std::unique_ptr<LiveEnvironment> live_environment_;  // builder thread only, after construction
  std::vector<LinkCloud> crane_clouds_;                // for the self-filter of new scans
  // The live map (with perception): merged by the builder thread only, after construction.
  bool live_ = false;
  std::unique_ptr<LiveMap> live_map_;
  uint64_t live_scans_ = 0;              // builder: updates merged into it
  std::vector<int> watched_links_;       // links with an environment pair (start_free, separation)
  std::vector<Aabb> link_box_L_;         // per model link: its cloud's box grown by its covering radius
  SeparationTerms separation_;
  bool separation_kept_ = false;
  std::unique_ptr<WorldSet> spare_;       // builder: a retired world set to reuse for the next version
  std::unique_ptr<PeopleSeparation> people_template_;  // boxes and zones; each world set gets a copy with its arrivals
  bool protective_stop_ = false;         // service thread: the flag's state (with resume_after)
  double clear_since_ = 0;
  uint32_t next_version_ = 1;
  std::atomic<uint64_t> environment_updates_{0};
  std::unique_ptr<WorldSet> current_;
  std::atomic<WorldSet*> built_{nullptr};    // builder → service: a new world to adopt
  std::atomic<WorldSet*> retired_{nullptr};  // service → builder: the old one to delete
  double start_time_ = 0;

  // Joint state and the report, preallocated.
  Eigen::VectorXd q_;
  bool have_joints_ = false;
  uint64_t joint_sequence_ = 0;
  double joint_received_at_ = 0, joint_sample_age_ = 0;
  protocol::JointState joint_msg_;
  protocol::DistanceReport report_;
  uint64_t cycle_ = 0;
  uint64_t reply_sequence_ = 0;
  uint32_t session_ = 0;
  std::vector<uint8_t> disagreeing_;  // per pair: the monitor's last check disagreed
  int disagreeing_pairs_ = 0;
  bool last_deadline_missed_ = false;
  double last_query_time_ = 0, max_query_time_ = 0;

  std::vector<ClientState> clients_;  // per config_.clients
  Eigen::VectorXd q_lower_, q_upper_;  // the model's joint limits widened by the tolerance
  // Atomic so that other threads (a status display, tests) may read them while requests run.
  std::array<std::atomic<uint64_t>, static_cast<std::size_t>(protocol::Counter::kCount)> counters_{};
  std::array<std::atomic<uint64_t>, protocol::kNumRejectReasons> rejected_{};

  // Environment update being received (service thread) and being built (builder thread).
  struct UpdateBuffer {
    uint32_t update_id = 0;
    uint64_t sender = 0;
    bool active = false;
    protocol::ChunkMode mode = protocol::ChunkMode::kMerge;
    uint16_t chunk_count = 0, chunks_received = 0;
    std::vector<uint8_t> received;  // per chunk index
    std::vector<float> points;      // xyz
    std::vector<int32_t> line;      // per point: the chunk (scan line) it came in
    std::vector<Eigen::Vector3d> origins_W;  // per line
    std::vector<uint8_t> line_kind;          // per line: protocol::ChunkKind
    double captured_at = 0;         // steady s: the oldest chunk's points were taken then
    Eigen::VectorXd q;              // the crane's pose when the update completed (self-filter)
    bool q_known = false;           // a joint state had arrived by then
    double completed_at = 0;
  };
  UpdateBuffer receiving_, building_;
  std::atomic<int> builder_state_{kIdle};
  std::mutex builder_mutex_;  // the builder's sleep only; the service thread never takes it
  std::condition_variable builder_wake_;
  std::thread builder_;
  std::array<char, 16384> names_{};  // the status reply's names block
  uint32_t names_size_ = 0;
  protocol::StatusReply status_;

  // Rate limits of the log lines that are not per rejection reason (ShouldLog over their counts).
  enum LogKind : int { kLogAbandoned, kLogChunkMismatch, kLogTooLarge, kLogDisagreement, kLogSession, kLogKinds };
  std::array<std::atomic<uint64_t>, kLogKinds> log_counts_{};
  bool ShouldLogKind(LogKind kind) noexcept { return ShouldLog(++log_counts_[static_cast<std::size_t>(kind)]); }

  static constexpr uint32_t kLogLines = 256;
  static constexpr std::size_t kLogLineSize = 256;
  std::array<std::array<char, kLogLineSize>, kLogLines> log_ring_{};
  std::atomic<uint32_t> log_head_{0}, log_tail_{0};  // single producer: the request path
  std::atomic<uint64_t> log_dropped_{0};
  std::mutex log_mutex_;  // serialises writing to the sink (never taken on the request path)
  LogSink log_ = nullptr;
  void* log_context_ = nullptr;
};

}  // namespace craneguard
