# A second crane through the same pipeline: the PATU 655-like forestry crane (models/patu655)
# swings its log grapple from the left of a log pile to a goal behind it and back, avoiding the
# pile seen only through the laser scan. Nothing in the controller, the world or the simulator is
# specific to it: the link names, sizes, limits and hydraulics all come from this file and the URDF.
scenario:
  name: patu655
  model: ../models/patu655/crane.urdf
  scene: ../models/scenes/forest_yard.yaml
  environment: {cloud: scan}
  start:
    tcp: [3.4, 2.6, 2.0]
    seed: [0.7, 0.6, -1.3, 0.3]    # slew, lift, fold, extension: elbow up
  goals:
    - {tcp: [5.4, -1.4, 2.0], time_limit: 80}
    - {tcp: [3.4, 2.6, 2.0], time_limit: 80}
  control_period: 0.01

distance:
  backend: eobb
  margin: 0.35
  delta_x: 0.35

collision:
  environment_links: [grapple, rotator, swing_link, extension, outer_boom, lift_boom]
  self_collision: true
  allowed: [[rotator, extension]]  # the rotator hangs under the extension's lug by design
  environment_margin: 0.35
  self_margin: 0.2
  points_per_link: 1000

controller:
  k_v: 0.6
  mu: 0.005
  rho_o: 0.35
  p_dot_max: 0.4
  damping: 0.05
  goal_tolerance: 0.05
  safety_layer: true
  d_safe: 0.10        # m: the longer links' clouds sit within ~5 cm of their surfaces
  p_ddot_max: 0.5

actuators:
  time_constant: 0.15          # a larger crane's slower valves and cylinders
  deadband: 0.06
  deadband_compensation: true
  max_acceleration_factor: 1.6
  command_delay: 0.01
  step: 0.001
  pendulum_length: 0.75        # to the grapple's centre of mass (period 1.74 s)
  pendulum_damping: 0.5

guidance:
  enabled: true         # a path through what the crane knows when the straight way is blocked or the APF stalls (docs/guidance.md)
