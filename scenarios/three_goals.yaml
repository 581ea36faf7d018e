# The paper's experiment with a third goal past the obstacle's far corner: from behind
# the box to its right-hand side, then back to the start. The way back passes the faces the
# scanner never saw (the right and the crane's side); their shadow counts as occupied.
scenario:
  name: three_goals
  model: ../models/hiab_xs033/crane.urdf
  scene: ../models/scenes/paper.yaml
  environment: {cloud: scan}       # the filtered scan, ~5500 points (cloud: voxels for the map's)
  start:
    tcp: [2.6, 1.9, 1.6]
    seed: [0.6, 0.5, -1.2, 0.3]    # slew, lift, fold, telescope: elbow up, as the crane works
  goals:
    - {tcp: [4.4, -0.4, 1.6], time_limit: 60}
    - {tcp: [3.3, -1.25, 1.6], time_limit: 60}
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
