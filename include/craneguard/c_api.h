/* craneguard's C interface: for C programs, PLC and Simulink S-function wrappers, and bindings
 * from other languages. Plain C types only; every call returns a cg_result and never lets an
 * exception or a signal out; cg_last_error() says what went wrong, naming the file or address.
 *
 * Two ways to get distances:
 *   in process  cg_world_*   the collision world of a scenario file, queried in this thread;
 *   over UDP    cg_client_*  a collision server (craneguard serve, docs/protocol.md).
 * Both fill the same cg_report. Any bit in cg_report.flags means the distances cannot be
 * trusted this cycle: stop (cg_world_step ramps its command down by itself).
 *
 * Units: meters, seconds, radians. Frames: W is the crane's world frame. Joint vectors hold
 * every joint of the model in URDF order (actuated and passive; cg_world_num_positions). */
#ifndef CRANEGUARD_C_API_H
#define CRANEGUARD_C_API_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define CG_C_API_VERSION 3 /* 2: clients take a key (the server authenticates every datagram); 3: live maps (data ages, protective stops, stamped scans) */
#define CG_MAX_PAIRS 256

typedef enum cg_result {
  CG_OK = 0,
  CG_ERROR_INVALID_ARGUMENT = 1, /* a null pointer, a wrong joint count, an index out of range */
  CG_ERROR_LOAD = 2,             /* a file is missing or malformed, or a backend unknown */
  CG_ERROR_NETWORK = 3,          /* the socket could not be opened or the address is invalid */
  CG_ERROR_TIMEOUT = 4,          /* no answer from the server in time: flags has CG_FLAG_LOST_SERVER */
  CG_ERROR_REJECTED = 5,         /* the server refused the request (e.g. a scan it cannot take) */
  CG_ERROR_INTERNAL = 6
} cg_result;

/* Safety flags of a report; the same bits as the wire protocol's. */
#define CG_FLAG_STALE_JOINTS 0x1u
#define CG_FLAG_STALE_ENVIRONMENT 0x2u
#define CG_FLAG_DEADLINE_MISSED 0x4u
#define CG_FLAG_DISAGREEMENT 0x8u
#define CG_FLAG_BACKEND_ERROR 0x10u
#define CG_FLAG_INVALID_JOINTS 0x20u
#define CG_FLAG_NO_JOINTS 0x40u
#define CG_FLAG_BUDGET_EXHAUSTED 0x80u /* a query ran out of its work budget: slow down (the stop ramp) */
#define CG_FLAG_CLEARANCE_LOW 0x100u /* a pair's certified clearance lower bound < limits.min_clearance */
/* speed and separation: a link is within the separation of something that arrived where a scan
   saw nothing (a person could be there): a protective stop, the stop ramp; clears by itself once
   every link has been clear for the scenario's people.resume_after */
#define CG_FLAG_PROTECTIVE_STOP 0x200u
#define CG_FLAG_LOST_SERVER 0x10000u

typedef enum cg_pair_status {
  CG_PAIR_WITHIN_MARGIN = 0, /* distance and closest points are set */
  CG_PAIR_BEYOND_MARGIN = 1, /* nothing within the pair's margin */
  CG_PAIR_INVALID_INPUT = 2,
  CG_PAIR_EMPTY_OBJECT = 3,
  CG_PAIR_ERROR = 4
} cg_pair_status;

typedef struct cg_pair_result {
  int status;        /* cg_pair_status */
  int disagreement;  /* 1: the server's monitor backend disagrees on this pair */
  double distance;   /* m; +inf when beyond the margin */
  double p_WCa[3];   /* closest point on the pair's first object (a crane link), W */
  double p_WCb[3];   /* closest point on the second object, W */
  double nhat_BA_W[3]; /* unit vector from Cb to Ca */
  /* m: certified lower bound on the true clearance (distance, or the margin beyond it, minus
     the terms below); may be negative (contact not ruled out); NaN when nothing was computed */
  double clearance_lower_bound;
  uint32_t clearance_terms; /* CG_TERM_* bits: what the bound subtracted */
  /* s: age of the newest scan data in the region the link is near (a server with a live map);
     +inf: nothing there was ever observed; NaN: not an environment pair, or no live map */
  double data_age;
} cg_pair_result;

/* Terms of cg_pair_result.clearance_lower_bound; the same bits as the wire protocol's. */
#define CG_TERM_COVERING_A 0x1u  /* the crane link's proven sampling covering radius */
#define CG_TERM_COVERING_B 0x2u  /* the other link's (self pairs) */
#define CG_TERM_ENV_SPACING 0x4u /* the scan's thinning spacing */
#define CG_TERM_ENV_VOXEL 0x8u   /* the voxel half-diagonal of an OctoMap-derived cloud */
#define CG_TERM_ENV_NOISE 0x10u  /* the scanner's range noise at 4 sigma */
#define CG_TERM_MAPPED_BOUNDARY 0x20u /* not a term: the nearest obstacle is the mapped volume's boundary (the working area's faces) */

typedef struct cg_report {
  uint32_t flags;               /* CG_FLAG_* bits; 0 = the distances are good */
  uint32_t environment_version; /* increases with every environment update */
  double joint_age;             /* s: age of the joint data the distances are for */
  double environment_age;       /* s: age of the newest environment data */
  double query_time;            /* s spent computing the distances */
  double round_trip;            /* s from sending to receiving (client; 0 in process) */
  double nearest_arrival;       /* m from the nearest link to anything that arrived (+inf: none, or no live map) */
  double separation;            /* m, the separation kept from people; NaN: none kept */
  int num_pairs;
  cg_pair_result pairs[CG_MAX_PAIRS];
} cg_report;

typedef struct cg_server_status {
  uint32_t flags;
  uint32_t environment_version;
  double uptime, joint_age, environment_age, last_query_time, max_query_time;
  uint64_t datagrams, replies, rejected, deadline_misses, disagreements, environment_updates;
  int num_positions, num_pairs;
  uint64_t protective_stops; /* protective stops begun since the server started */
} cg_server_status;

/* The message of the last failed call in this thread ("" after a success). */
const char* cg_last_error(void);
const char* cg_result_string(cg_result result);
/* "stale_joints,deadline_missed" or "ok"; writes at most `size` bytes including the NUL. */
void cg_flags_string(uint32_t flags, char* buffer, size_t size);

/* ---- in process --------------------------------------------------------------------------- */
typedef struct cg_world cg_world;

/* Builds the world of a scenario (e.g. scenarios/paper.yaml): crane model, environment, distance
 * backend, collision pairs and controller. Takes about a second (it scans the scene). */
cg_result cg_world_create(const char* scenario_yaml, cg_world** world);
void cg_world_destroy(cg_world* world);
int cg_world_num_positions(const cg_world* world);
int cg_world_num_actuated(const cg_world* world);
int cg_world_num_pairs(const cg_world* world);
/* The index in q of actuated joint i (the order of q_dot), or -1 when out of range. */
int cg_world_actuated_position(const cg_world* world, int actuated);
/* "grabber/environment", ...; NULL for an index out of range. */
const char* cg_world_pair_name(const cg_world* world, int pair);
const char* cg_world_backend(const cg_world* world);
/* Poses the links for q and answers every pair. Real-time: no allocation, no lock. */
cg_result cg_world_update(cg_world* world, const double* q, int num_positions, cg_report* report);
/* One control cycle: cg_world_update, then the scenario's controller towards the TCP goal
 * goal_W, writing num_actuated joint velocities (rad/s, m/s) to q_dot. When the report has a
 * flag set, q_dot ramps down towards zero instead. Real-time. */
cg_result cg_world_step(cg_world* world, const double* q, int num_positions, const double goal_W[3], double* q_dot,
                        int num_actuated, cg_report* report);
/* The scenario's start configuration (the IK solution for its start TCP), num_positions values. */
cg_result cg_world_start_configuration(const cg_world* world, double* q, int num_positions);

/* ---- a collision server over UDP ----------------------------------------------------------- */
typedef struct cg_client cg_client;

/* host is an IPv4 address ("127.0.0.1"); timeout_s bounds every request; key_file is this
 * client's key file (client_id and a 32-byte key; the server's configuration names the same file;
 * it must not be readable by others unless it is a demo key). Every datagram is MACed under the
 * key and every answer checked with it. Does not contact the server: a server that starts later
 * (or restarts) is simply answered by then. CG_ERROR_LOAD when the key file is bad. */
cg_result cg_client_create(const char* host, int port, double timeout_s, const char* key_file, cg_client** client);
/* The same with the key given as bytes (an embedded controller without a file system):
 * client_id ≥ 1 and key_size == 32. */
cg_result cg_client_create_with_key(const char* host, int port, double timeout_s, uint32_t client_id, const uint8_t* key,
                                    size_t key_size, cg_client** client);
void cg_client_destroy(cg_client* client);
/* Sends q (read sample_age s ago) and waits for its report. CG_ERROR_TIMEOUT when none came;
 * report->flags then has CG_FLAG_LOST_SERVER. No allocation. */
cg_result cg_client_query(cg_client* client, const double* q, int num_positions, double sample_age, cg_report* report);
/* A report for the latest joints the server holds (sent by any client). */
cg_result cg_client_request_report(cg_client* client, cg_report* report);
cg_result cg_client_status(cg_client* client, cg_server_status* status);
/* Points are in the crane's frame W (its base at the origin), where a float keeps 1 mm within
 * 16 km: georeferenced (UTM) points are expressed in W in double first, p_W = R_UW^T (p_U - p_UB)
 * with the server scenario's environment.base_pose (docs/protocol.md). */
/* Sends a scan (num_points × xyz floats, W) seen from origin_W; replace != 0 replaces the
 * environment, else it is merged. Returns when the server has queued it for building. */
cg_result cg_client_send_scan(cg_client* client, const float* xyz, size_t num_points, const double origin_W[3], int replace);
/* One scan line for a server's live map, merged: num_points × xyz floats (W) seen from
 * origin_W, taken sample_age s before this call (≥ 0). free_beams != 0: the points are the ends
 * of beams that met nothing before them (no echo within range): free space up to them. */
cg_result cg_client_send_scan_line(cg_client* client, const float* xyz, size_t num_points, const double origin_W[3],
                                   double sample_age, int free_beams);

#ifdef __cplusplus
}
#endif

#endif /* CRANEGUARD_C_API_H */
