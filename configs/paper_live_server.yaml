# The collision server keeping a live map: the paper's crane with a worker walking past
# (scenarios/paper_person.yaml). The scenario's perception: section makes the server merge the
# scans streamed to it into a live map (docs/perception.md) instead of serving one static scan:
# the crane moves only through space they observed free, every environment pair reports the age
# of the newest data near its link, and the server keeps the people separation (protective_stop).
#   craneguard serve configs/paper_live_server.yaml
#   craneguard simulate scenarios/paper_person.yaml --server 127.0.0.1:47801 \
#       --server-key configs/demo_keys/crane.key --server-scan-key configs/demo_keys/scanner.key
server:
  scenario: ../scenarios/paper_person.yaml
  address: 127.0.0.1
  port: 47801
  max_update_points: 1000000          # the start: the mast sweep and a revolution of each lidar, ~400 000 beams
  max_environment_points: 300000      # occupied and unobserved-frontier cells (~20 000 on this scene)
  clients:
    - {name: crane, roles: [joint_sensor, controller], key_file: demo_keys/crane.key}
    - {name: scanner, roles: [scanner], key_file: demo_keys/scanner.key}

limits:
  joint_max_age: 0.05
  joint_limit_tolerance: 0.01
  environment_max_age: 0.5   # s: the lidars merge every 0.1 s; older than this the map is stale (stop)
  query_deadline: 0.008
