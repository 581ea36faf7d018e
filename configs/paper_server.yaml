# The collision server for the paper's scenario: the same crane, scan, backend and pairs as
# `craneguard simulate scenarios/paper.yaml`, answered over UDP (docs/protocol.md).
server:
  scenario: ../scenarios/paper_fast.yaml   # model, environment, distance backend (dualtree), collision pairs
  address: 127.0.0.1
  port: 47800
  max_update_points: 1000000          # points in one environment update
  max_environment_points: 300000      # the environment after a merge (the paper's scan: ~5500)
  # Who may talk to the server: every datagram carries a MAC under its client's key (protocol.md).
  # These are DEMO keys, published with the source: make your own for a real crane
  # (craneguard keygen ID FILE) and keep them mode 0600.
  clients:
    - {name: crane, roles: [joint_sensor, controller], key_file: demo_keys/crane.key}
    - {name: scanner, roles: [scanner], key_file: demo_keys/scanner.key}
    - {name: operator, roles: [controller], key_file: demo_keys/operator.key}

limits:
  joint_max_age: 0.05        # s: older joint data is reported as stale_joints
  joint_limit_tolerance: 0.01  # rad or m beyond the URDF limits still accepted; further: invalid_joints
  environment_max_age: 0     # s: 0 = the bundled environment is a static scan, never stale
  query_deadline: 0.008      # s: within the 10 ms cycle, leaving 2 ms for the controller

# A second, diverse backend checks the primary continuously: 2 of the 26 pairs per cycle, so each
# pair once per 13 cycles (0.13 s). nanoflann_exact is another library, tree and traversal than
# dualtree (docs/protocol.md, the monitor) and costs tens of µs a cycle where brute force cost
# milliseconds; both are exact on the same clouds (the same distance up to double rounding), so
# any difference beyond that is a fault.
monitor:
  backend: nanoflann_exact
  every: 13
  bound: 1.0e-9              # m
