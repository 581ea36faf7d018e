# The paper's experiment with a person walking past: the lidars on the crane see them come and
# go, the live map forgets where they were, and the judge measures the crane's separation.
scenario:
  name: paper_person
  model: ../models/hiab_xs033/crane.urdf
  scene: ../models/scenes/paper_person.yaml
  environment: {cloud: scan}       # the filtered scan, ~5500 points (cloud: voxels for the map's)
  start:
    tcp: [2.6, 1.9, 1.6]
    seed: [0.6, 0.5, -1.2, 0.3]    # slew, lift, fold, telescope: elbow up, as the crane works
  goals:
    - {tcp: [4.4, -0.4, 1.6], time_limit: 90}   # the worker stands beside it for 32 s
    - {tcp: [2.6, 1.9, 1.6], time_limit: 60}
  control_period: 0.01             # the paper's 10 ms

distance:
  backend: eobb
  margin: 0.3
  delta_x: 0.3

collision:
  environment_links: [grabber, rotator, swing_link, extension, jib, boom]
  self_collision: true
  allowed: [[rotator, extension]]  # the rotator hangs 5 cm under the extension's lug by design
  environment_margin: 0.3
  self_margin: 0.2
  points_per_link: 1000            # the paper's 1000 points per part

controller:
  k_v: 0.6            # 1/s
  mu: 0.004           # m^3/s
  rho_o: 0.3          # m, = the margin
  p_dot_max: 0.35     # m/s
  damping: 0.05
  goal_tolerance: 0.05
  safety_layer: true
  d_safe: 0.08        # m: the clouds sit within ~6 cm of the true surfaces
  p_ddot_max: 0.5     # m/s^2, TCP acceleration limit (keeps the grabber from swinging)

actuators:
  time_constant: 0.12
  deadband: 0.05
  deadband_compensation: true
  max_acceleration_factor: 2.0
  command_delay: 0.01
  step: 0.001
  pendulum_length: 0.6
  pendulum_damping: 0.5   # damping ratio with the link brake most grabber links carry (0.15 free)

guidance:
  enabled: true         # a path through what the crane knows when the straight way is blocked or the APF stalls (docs/guidance.md)

perception:                 # the live map: the crane moves only through space observed free (docs/perception.md)
  resolution: 0.05          # m, the map's cell
  self_filter_padding: 0.05 # m beyond the link clouds' covering radius
  start_free: 0.25           # m around the watched links at the start, declared free (checked against the scene)
  merge_period: 0.1         # s: one revolution
  scanners:                 # two 32-beam dome lidars (90 deg vertical field), one on the boom tip, one on the extension tip
    - name: boom_lidar
      link: boom
      pose: {xyz: [1.90, 0.0, 0.25]}
      beams: 32
      elevation_deg: [-45, 45]
      azimuth_step_deg: 0.7 
      max_range: 50
    - name: tip_lidar
      link: extension
      pose: {xyz: [1.40, 0.0, 0.20]}
      beams: 32
      elevation_deg: [-45, 45]
      azimuth_step_deg: 0.7 
      max_range: 50
      seed: 2
