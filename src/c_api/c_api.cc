// The C interface over the C++ library: every entry point catches everything, reports through
// a thread-local message buffer (no allocation on the real-time calls' error paths), and keeps
// the C++ objects behind opaque handles.

#include "craneguard/c_api.h"

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <exception>
#include <limits>
#include <memory>
#include <new>
#include <string>

#include "craneguard/client/server_client.h"
#include "craneguard/common/error.h"
#include "craneguard/control/apf_controller.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/sim/scenario.h"

using namespace craneguard;

struct cg_world {
  Scenario scenario;
  RobotModel model;
  EnvironmentModel environment;
  std::unique_ptr<CollisionWorld> world;
  std::unique_ptr<ApfController> controller;
  Eigen::VectorXd q_start;
  Eigen::VectorXd u;
  std::string backend;
};

struct cg_client {
  std::unique_ptr<ServerClient> client;
  std::unique_ptr<protocol::DistanceReport> report = std::make_unique<protocol::DistanceReport>();
  std::unique_ptr<protocol::StatusReply> status = std::make_unique<protocol::StatusReply>();
};

namespace {

thread_local char g_error[1024] = "";

cg_result Fail(cg_result code, const char* format, ...) {
  va_list args;
  va_start(args, format);
  std::vsnprintf(g_error, sizeof g_error, format, args);
  va_end(args);
  return code;
}

cg_result Ok() {
  g_error[0] = '\0';
  return CG_OK;
}

// Runs a non-real-time body, turning exceptions into codes and messages.
template <typename F>
cg_result Guard(F&& body) {
  try {
    return body();
  } catch (const LoadError& e) {
    return Fail(CG_ERROR_LOAD, "%s", e.what());
  } catch (const ArgumentError& e) {
    return Fail(CG_ERROR_INVALID_ARGUMENT, "%s", e.what());
  } catch (const std::bad_alloc&) {
    return Fail(CG_ERROR_INTERNAL, "out of memory");
  } catch (const std::exception& e) {
    return Fail(CG_ERROR_INTERNAL, "%s", e.what());
  } catch (...) {
    return Fail(CG_ERROR_INTERNAL, "unknown error");
  }
}

void FillReport(const std::vector<PairResult>& results, uint32_t flags, double query_time, cg_report* report) {
  report->flags = flags;
  report->environment_version = 1;
  report->joint_age = 0;
  report->environment_age = 0;
  report->query_time = query_time;
  report->round_trip = 0;
  report->nearest_arrival = std::numeric_limits<double>::infinity();
  report->separation = std::numeric_limits<double>::quiet_NaN();
  report->num_pairs = static_cast<int>(results.size());
  for (std::size_t i = 0; i < results.size() && i < CG_MAX_PAIRS; ++i) {
    const PairResult& r = results[i];
    cg_pair_result& out = report->pairs[i];
    out.status = static_cast<int>(r.status);
    out.disagreement = 0;
    out.distance = r.distance;
    out.clearance_lower_bound = r.clearance_lower_bound_m;
    out.clearance_terms = r.clearance_terms;
    out.data_age = std::numeric_limits<double>::quiet_NaN();
    for (int k = 0; k < 3; ++k) {
      out.p_WCa[k] = r.p_WCa[k];
      out.p_WCb[k] = r.p_WCb[k];
      out.nhat_BA_W[k] = r.nhat_BA_W[k];
    }
  }
}

void FillReport(const protocol::DistanceReport& in, double round_trip, cg_report* report) {
  report->flags = in.flags;
  report->environment_version = in.environment_version;
  report->joint_age = in.joint_age;
  report->environment_age = in.environment_age;
  report->query_time = in.query_time;
  report->round_trip = round_trip;
  report->nearest_arrival = in.nearest_arrival;
  report->separation = in.separation;
  report->num_pairs = in.num_pairs > CG_MAX_PAIRS ? CG_MAX_PAIRS : in.num_pairs;
  for (int i = 0; i < report->num_pairs; ++i) {
    const protocol::PairRecord& r = in.pairs[static_cast<std::size_t>(i)];
    cg_pair_result& out = report->pairs[i];
    out.status = r.status;
    out.disagreement = r.flags & 1;
    out.distance = r.distance;
    out.clearance_lower_bound = r.clearance_lower_bound;
    out.clearance_terms = r.clearance_terms;
    out.data_age = r.data_age;
    for (int k = 0; k < 3; ++k) {
      out.p_WCa[k] = r.p_WCa[static_cast<std::size_t>(k)];
      out.p_WCb[k] = r.p_WCb[static_cast<std::size_t>(k)];
      out.nhat_BA_W[k] = r.nhat_BA_W[static_cast<std::size_t>(k)];
    }
  }
}

void LostReport(cg_report* report) {
  report->flags = CG_FLAG_LOST_SERVER;
  report->num_pairs = 0;
  report->nearest_arrival = std::numeric_limits<double>::quiet_NaN();
  report->separation = std::numeric_limits<double>::quiet_NaN();
  report->query_time = report->round_trip = 0;
  report->joint_age = report->environment_age = std::numeric_limits<double>::quiet_NaN();
}

// The C report for the client's last answer, or the lost-server report and its message.
cg_result Answer(cg_client* client, uint32_t flags, cg_report* report) {
  if (flags & protocol::kLostServer) {
    LostReport(report);
    return Fail(CG_ERROR_TIMEOUT, "no report from %s:%d within %g s", client->client->options().address.c_str(),
                client->client->options().port, client->client->options().timeout);
  }
  FillReport(*client->report, client->client->last_round_trip(), report);
  return Ok();
}

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

}  // namespace

extern "C" {

const char* cg_last_error(void) { return g_error; }

const char* cg_result_string(cg_result result) {
  switch (result) {
    case CG_OK: return "ok";
    case CG_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case CG_ERROR_LOAD: return "load error";
    case CG_ERROR_NETWORK: return "network error";
    case CG_ERROR_TIMEOUT: return "timeout";
    case CG_ERROR_REJECTED: return "rejected";
    case CG_ERROR_INTERNAL: return "internal error";
  }
  return "unknown result";
}

static_assert(CG_FLAG_PROTECTIVE_STOP == protocol::kProtectiveStop && CG_FLAG_CLEARANCE_LOW == protocol::kClearanceLow &&
                  CG_FLAG_LOST_SERVER == protocol::kLostServer,
              "the C API's flags are the protocol's");

void cg_flags_string(uint32_t flags, char* buffer, size_t size) {
  if (buffer) protocol::FlagsToString(flags, buffer, size);
}

cg_result cg_world_create(const char* scenario_yaml, cg_world** world) {
  if (!world) return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_world_create: world is NULL");
  *world = nullptr;
  if (!scenario_yaml) return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_world_create: scenario_yaml is NULL");
  return Guard([&] {
    auto w = std::make_unique<cg_world>();
    w->scenario = Scenario::Load(scenario_yaml);
    w->model = LoadUrdf(w->scenario.model);
    const Scene scene = LoadScene(w->scenario.scene);
    w->environment = BuildScenarioEnvironment(w->scenario, scene);
    w->world = std::make_unique<CollisionWorld>(w->model, w->scenario.collision,
                                                EnvironmentGeometry(w->environment),
                                                CreateBackend(w->scenario.distance));
    w->world->SetMappedVolume(w->environment.mapped_volume_W);
    w->controller = std::make_unique<ApfController>(w->model, w->scenario.controller, w->scenario.actuators, w->scenario.actuator_uncertainty);
    w->q_start = ScenarioStartConfiguration(w->scenario, w->model);
    w->u = Eigen::VectorXd::Zero(w->model.num_actuated());
    w->backend = w->world->backend().name();
    CG_THROW_UNLESS(w->world->pairs().size() <= CG_MAX_PAIRS, scenario_yaml, ": more pairs than a cg_report holds");
    *world = w.release();
    return Ok();
  });
}

void cg_world_destroy(cg_world* world) { delete world; }
int cg_world_num_positions(const cg_world* world) { return world ? world->model.num_positions() : 0; }
int cg_world_num_actuated(const cg_world* world) { return world ? world->model.num_actuated() : 0; }
int cg_world_num_pairs(const cg_world* world) { return world ? static_cast<int>(world->world->pairs().size()) : 0; }
int cg_world_actuated_position(const cg_world* world, int actuated) {
  if (!world) return -1;
  for (const Joint& j : world->model.joints())
    if (j.actuated_index == actuated && actuated >= 0) return j.q_index;
  return -1;
}

const char* cg_world_backend(const cg_world* world) { return world ? world->backend.c_str() : nullptr; }

const char* cg_world_pair_name(const cg_world* world, int pair) {
  if (!world || pair < 0 || pair >= cg_world_num_pairs(world)) return nullptr;
  return world->world->pairs()[static_cast<std::size_t>(pair)].name.c_str();
}

cg_result cg_world_update(cg_world* world, const double* q, int num_positions, cg_report* report) {
  if (!world || !q || !report) return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_world_update: world, q and report must not be NULL");
  if (num_positions != world->model.num_positions())
    return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_world_update: %d joint positions given, the model %s has %d", num_positions,
                world->scenario.model.c_str(), world->model.num_positions());
  const double t0 = Now();
  const WorldStatus status = world->world->Update(Eigen::Map<const Eigen::VectorXd>(q, num_positions));
  uint32_t flags = 0;
  if (status == WorldStatus::kBadJointVector) flags = CG_FLAG_INVALID_JOINTS;
  else if (status == WorldStatus::kBudgetExhausted) flags = CG_FLAG_BUDGET_EXHAUSTED;
  else if (status != WorldStatus::kOk) flags = CG_FLAG_BACKEND_ERROR;
  FillReport(world->world->results(), flags, Now() - t0, report);
  if (status == WorldStatus::kBadJointVector)
    return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_world_update: a joint position is not finite or outside the model");
  return Ok();
}

cg_result cg_world_step(cg_world* world, const double* q, int num_positions, const double goal_W[3], double* q_dot,
                        int num_actuated, cg_report* report) {
  if (!world || !q || !goal_W || !q_dot || !report)
    return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_world_step: world, q, goal_W, q_dot and report must not be NULL");
  if (num_actuated != world->model.num_actuated())
    return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_world_step: q_dot has %d entries, the model has %d actuated joints", num_actuated,
                world->model.num_actuated());
  const cg_result r = cg_world_update(world, q, num_positions, report);
  if (r != CG_OK && report->flags == 0) return r;  // bad arguments: nothing computed
  Eigen::Map<Eigen::VectorXd> u(q_dot, num_actuated);
  if (report->flags != 0) {
    world->controller->StopStep(u);
  } else {
    const Eigen::Vector3d p_WGd(goal_W[0], goal_W[1], goal_W[2]);
    world->controller->Step(*world->world, Eigen::Map<const Eigen::VectorXd>(q, num_positions), p_WGd, true, u);
  }
  return r;
}

cg_result cg_world_start_configuration(const cg_world* world, double* q, int num_positions) {
  if (!world || !q) return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_world_start_configuration: world and q must not be NULL");
  if (num_positions != world->model.num_positions())
    return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_world_start_configuration: room for %d positions, the model has %d", num_positions,
                world->model.num_positions());
  for (int i = 0; i < num_positions; ++i) q[i] = world->q_start[i];
  return Ok();
}

namespace {
// The client for a key that is already checked; the ServerClient's LoadErrors are about the address.
cg_result CreateClient(const char* what, const char* host, int port, double timeout_s, const ClientKey& key, cg_client** client) {
  const cg_result r = Guard([&] {
    auto c = std::make_unique<cg_client>();
    ClientOptions o;
    o.address = host;
    o.port = port;
    o.timeout = timeout_s;
    o.key = key;
    c->client = std::make_unique<ServerClient>(o);
    *client = c.release();
    return Ok();
  });
  (void)what;
  return r == CG_ERROR_LOAD ? CG_ERROR_NETWORK : r;
}

cg_result CheckClientArguments(const char* what, const char* host, int port, double timeout_s, cg_client** client) {
  if (!client) return Fail(CG_ERROR_INVALID_ARGUMENT, "%s: client is NULL", what);
  *client = nullptr;
  if (!host) return Fail(CG_ERROR_INVALID_ARGUMENT, "%s: host is NULL", what);
  if (port < 1 || port > 65535) return Fail(CG_ERROR_INVALID_ARGUMENT, "%s: port %d is not in [1, 65535]", what, port);
  if (!(timeout_s > 0)) return Fail(CG_ERROR_INVALID_ARGUMENT, "%s: the timeout must be > 0 s", what);
  return CG_OK;
}
}  // namespace

cg_result cg_client_create(const char* host, int port, double timeout_s, const char* key_file, cg_client** client) {
  if (const cg_result r = CheckClientArguments("cg_client_create", host, port, timeout_s, client); r != CG_OK) return r;
  if (!key_file) return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_client_create: key_file is NULL");
  ClientKey key;
  if (const cg_result r = Guard([&] {
        key = LoadKeyFile(key_file);
        return Ok();
      });
      r != CG_OK)
    return r;
  return CreateClient("cg_client_create", host, port, timeout_s, key, client);
}

cg_result cg_client_create_with_key(const char* host, int port, double timeout_s, uint32_t client_id, const uint8_t* key,
                                    size_t key_size, cg_client** client) {
  if (const cg_result r = CheckClientArguments("cg_client_create_with_key", host, port, timeout_s, client); r != CG_OK) return r;
  if (!key || key_size != kKeySize || client_id == 0)
    return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_client_create_with_key: needs client_id >= 1 and a %zu-byte key", kKeySize);
  ClientKey k;
  if (const cg_result r = Guard([&] {
        k = MakeClientKey(client_id, key, key_size);
        return Ok();
      });
      r != CG_OK)
    return r;
  return CreateClient("cg_client_create_with_key", host, port, timeout_s, k, client);
}

void cg_client_destroy(cg_client* client) { delete client; }

cg_result cg_client_query(cg_client* client, const double* q, int num_positions, double sample_age, cg_report* report) {
  if (!client || !q || !report) return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_client_query: client, q and report must not be NULL");
  if (num_positions < 0 || num_positions > protocol::kMaxPositions)
    return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_client_query: %d joint positions (at most %d)", num_positions, protocol::kMaxPositions);
  return Answer(client, client->client->Query(Eigen::Map<const Eigen::VectorXd>(q, num_positions), sample_age, client->report.get()),
                report);
}

cg_result cg_client_request_report(cg_client* client, cg_report* report) {
  if (!client || !report) return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_client_request_report: client and report must not be NULL");
  return Answer(client, client->client->RequestReport(client->report.get()), report);
}

cg_result cg_client_status(cg_client* client, cg_server_status* status) {
  if (!client || !status) return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_client_status: client and status must not be NULL");
  if (!client->client->GetStatus(client->status.get()))
    return Fail(CG_ERROR_TIMEOUT, "no status from %s:%d", client->client->options().address.c_str(), client->client->options().port);
  const protocol::StatusReply& s = *client->status;
  using protocol::Counter;
  auto counter = [&](Counter c) { return s.counters[static_cast<std::size_t>(c)]; };
  status->flags = s.flags;
  status->environment_version = s.environment_version;
  status->uptime = s.uptime;
  status->joint_age = s.joint_age;
  status->environment_age = s.environment_age;
  status->last_query_time = s.last_query_time;
  status->max_query_time = s.max_query_time;
  status->datagrams = counter(Counter::kDatagrams);
  status->replies = counter(Counter::kReplies);
  status->rejected = counter(Counter::kRejected);
  status->deadline_misses = counter(Counter::kDeadlineMisses);
  status->disagreements = counter(Counter::kDisagreements);
  status->environment_updates = counter(Counter::kEnvironmentUpdates);
  status->num_positions = s.num_positions;
  status->num_pairs = s.num_pairs;
  status->protective_stops = counter(Counter::kProtectiveStops);
  return Ok();
}

cg_result cg_client_send_scan(cg_client* client, const float* xyz, size_t num_points, const double origin_W[3], int replace) {
  if (!client || !xyz || !origin_W) return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_client_send_scan: client, xyz and origin_W must not be NULL");
  if (num_points == 0) return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_client_send_scan: the scan has no points");
  return Guard([&] {
    PointCloud cloud;
    cloud.points = Eigen::Map<const Eigen::Matrix3Xf>(xyz, 3, static_cast<Eigen::Index>(num_points));
    const protocol::AckState state = client->client->SendEnvironment(
        cloud, Eigen::Vector3d(origin_W[0], origin_W[1], origin_W[2]), replace ? protocol::ChunkMode::kReplace : protocol::ChunkMode::kMerge);
    if (state == protocol::AckState::kQueued) return Ok();
    if (state == protocol::AckState::kReceiving)
      return Fail(CG_ERROR_TIMEOUT, "the server at %s:%d did not acknowledge the scan", client->client->options().address.c_str(),
                  client->client->options().port);
    return Fail(CG_ERROR_REJECTED, "the server at %s:%d %s the scan", client->client->options().address.c_str(),
                client->client->options().port, state == protocol::AckState::kBusy ? "was busy and did not take" : "rejected");
  });
}

cg_result cg_client_send_scan_line(cg_client* client, const float* xyz, size_t num_points, const double origin_W[3],
                                   double sample_age, int free_beams) {
  if (!client || !xyz || !origin_W) return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_client_send_scan_line: client, xyz and origin_W must not be NULL");
  if (num_points == 0) return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_client_send_scan_line: the line has no points");
  if (!(sample_age >= 0) || !std::isfinite(sample_age))
    return Fail(CG_ERROR_INVALID_ARGUMENT, "cg_client_send_scan_line: sample_age must be finite and not negative, got %g", sample_age);
  return Guard([&] {
    Scan scan;
    const Eigen::Vector3d o(origin_W[0], origin_W[1], origin_W[2]);
    scan.origins_W.push_back(o);
    if (free_beams) {
      for (size_t i = 0; i < num_points; ++i) {
        const Eigen::Vector3d end(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
        const double range = (end - o).norm();
        if (!(range > 0) || !std::isfinite(range)) continue;
        scan.no_return_dir_W.push_back(((end - o) / range).cast<float>());
        scan.no_return_line.push_back(0);
        scan.no_return_range_m.push_back(static_cast<float>(range));
      }
    } else {
      scan.points.points = Eigen::Map<const Eigen::Matrix3Xf>(xyz, 3, static_cast<Eigen::Index>(num_points));
      scan.line.assign(num_points, 0);
    }
    const protocol::AckState state = client->client->SendScan(scan, sample_age, std::numeric_limits<double>::infinity());
    if (state == protocol::AckState::kQueued) return Ok();
    if (state == protocol::AckState::kReceiving)
      return Fail(CG_ERROR_TIMEOUT, "the server at %s:%d did not acknowledge the scan line", client->client->options().address.c_str(),
                  client->client->options().port);
    return Fail(CG_ERROR_REJECTED, "the server at %s:%d %s the scan line", client->client->options().address.c_str(),
                client->client->options().port, state == protocol::AckState::kBusy ? "was busy and did not take" : "rejected");
  });
}

}  // extern "C"
