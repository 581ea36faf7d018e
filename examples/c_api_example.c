/* craneguard from C: the paper's crane in process, driven by the bundled controller towards a
 * goal for a few seconds of simulated time; then, given a server address, the same queries over
 * UDP to `craneguard serve`.
 *
 *   c_api_example scenarios/paper.yaml [HOST PORT KEY_FILE]   (KEY_FILE: configs/demo_keys/crane.key)
 *
 * Built as C99 (not C++) to prove the header is plain C. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "craneguard/c_api.h"

static cg_report report; /* large (256 pairs): static, not on the stack */

static double MinDistance(const cg_report* r) {
  double d = INFINITY;
  int i;
  for (i = 0; i < r->num_pairs; ++i)
    if (r->pairs[i].status == CG_PAIR_WITHIN_MARGIN && r->pairs[i].distance < d) d = r->pairs[i].distance;
  return d;
}

/* The certified lower bound on the true clearance over every pair (beyond its margin: the margin
 * less the pair's terms). */
static double MinClearanceBound(const cg_report* r) {
  double d = INFINITY;
  int i;
  for (i = 0; i < r->num_pairs; ++i)
    if (r->pairs[i].clearance_lower_bound < d) d = r->pairs[i].clearance_lower_bound;
  return d;
}

static int InProcess(const char* scenario) {
  cg_world* world = NULL;
  double q[32], q_dot[32];
  const double goal_W[3] = {4.4, -0.4, 1.6}; /* behind the obstacle, as in the paper */
  const double dt = 0.01;
  char flags[128];
  int n, m, cycle, i;
  double nearest = INFINITY, bound = INFINITY; /* over the last second */
  if (cg_world_create(scenario, &world) != CG_OK) {
    fprintf(stderr, "c_api_example: %s\n", cg_last_error());
    return 1;
  }
  n = cg_world_num_positions(world);
  m = cg_world_num_actuated(world);
  printf("in process: %s backend, %d pairs, %d joint positions (%d actuated)\n", cg_world_backend(world), cg_world_num_pairs(world), n,
         m);
  cg_world_start_configuration(world, q, n);
  for (cycle = 0; cycle <= 2000; ++cycle) { /* 20 s towards the goal behind the obstacle */
    if (cg_world_step(world, q, n, goal_W, q_dot, m, &report) != CG_OK) {
      fprintf(stderr, "c_api_example: %s\n", cg_last_error());
      cg_world_destroy(world);
      return 1;
    }
    /* An ideal actuator: integrate the commanded velocities (the passive swing joints stay put). */
    for (i = 0; i < m; ++i) q[cg_world_actuated_position(world, i)] += q_dot[i] * dt;
    if (MinDistance(&report) < nearest) nearest = MinDistance(&report);
    if (MinClearanceBound(&report) < bound) bound = MinClearanceBound(&report);
    if (cycle % 100 == 0) {
      cg_flags_string(report.flags, flags, sizeof flags);
      printf("  t = %4.2f s: nearest pair %.3f m (certified clearance >= %.3f m) over the last second, status %s, query %.3f ms\n",
             cycle * dt, nearest, bound, flags, report.query_time * 1e3);
      nearest = bound = INFINITY;
    }
  }
  /* Bad input is an error code and a message, never a crash. */
  q[0] = NAN;
  if (cg_world_update(world, q, n, &report) != CG_OK) printf("  NaN joint: %s\n", cg_last_error());
  if (cg_world_update(world, q, n - 1, &report) != CG_OK) printf("  short vector: %s\n", cg_last_error());
  cg_world_destroy(world);
  return 0;
}

static int OverUdp(const char* scenario, const char* host, int port, const char* key_file, double timeout_s) {
  cg_world* world = NULL;
  cg_client* client = NULL;
  cg_server_status status;
  double q[32];
  char flags[128];
  int n, i;
  cg_result r;
  /* The start configuration comes from the in-process model; the distances from the server. */
  if (cg_world_create(scenario, &world) != CG_OK || cg_client_create(host, port, timeout_s, key_file, &client) != CG_OK) {
    fprintf(stderr, "c_api_example: %s\n", cg_last_error());
    cg_world_destroy(world);
    return 1;
  }
  n = cg_world_num_positions(world);
  cg_world_start_configuration(world, q, n);
  for (i = 0; i < 20; ++i) { /* the server may still be starting */
    r = cg_client_query(client, q, n, 0.0, &report);
    if (r == CG_OK) break;
  }
  if (r != CG_OK) {
    fprintf(stderr, "c_api_example: %s\n", cg_last_error());
    cg_client_destroy(client);
    cg_world_destroy(world);
    return 1;
  }
  cg_flags_string(report.flags, flags, sizeof flags);
  printf("over UDP: %d pairs, status %s, nearest %.3f m, round trip %.3f ms\n", report.num_pairs, flags, MinDistance(&report),
         report.round_trip * 1e3);
  if (cg_client_status(client, &status) == CG_OK)
    printf("  server: up %.1f s, %llu datagrams, %llu rejected, environment version %u\n", status.uptime,
           (unsigned long long)status.datagrams, (unsigned long long)status.rejected, status.environment_version);
  cg_client_destroy(client);
  cg_world_destroy(world);
  return 0;
}

int main(int argc, char** argv) {
  /* TIMEOUT_S: how long a query waits for its report (default 0.1 s, ten control cycles). */
  if (argc != 2 && argc != 5 && argc != 6) {
    fprintf(stderr, "usage: %s SCENARIO.yaml [HOST PORT KEY_FILE [TIMEOUT_S]]\n", argv[0]);
    return 2;
  }
  if (InProcess(argv[1]) != 0) return 1;
  if (argc >= 5) return OverUdp(argv[1], argv[2], atoi(argv[3]), argv[4], argc == 6 ? atof(argv[5]) : 0.1);
  return 0;
}
