# A wall radial to the slew axis with a gap through it: the slew must cross it, through the gap
# or over the wall; goals behind it.
family:
  name: wall_gap
  base: ../paper.yaml
  backend: dualtree                # the production backend (paper.yaml keeps the paper's eobb)
  seed: 1
  region:
    radius: [2.6, 4.6]             # m from the slew axis: starts, obstacles and goals
    tcp_height: [0.9, 2.2]         # m
    start_slew_deg: [-180, 180]
    obstacle_angle_deg: [25, 90]   # the obstacles' slew angle beyond the start's
    working_area: {min: [-5.6, -5.6, 0.0], max: [5.6, 5.6, 4.2]}   # every link's reach; its bottom face is the floor's top: the ground where it is, also where no scan saw it
  start: {random: true, clearance: 0.5}
  obstacles:
    - {kind: wall, count: 1, length: [4.0, 6.0], thickness: [0.15, 0.3], height: [1.0, 1.6], gap: [1.2, 1.8]}
  goals: {count: 1, placement: behind, distance: [0.7, 1.5], time_limit: 60}
  scanner: {mount: mast, mast_height: 4.5, mast_distance: 1.5, offset: [0.5, 0.5, 0.3], heading_deg: 15, dropout: [0.0, 0.05], outliers: 0.0}
  hydraulics:                      # the ranges of valve-controlled loader cranes: lag 0.05-0.2 s, deadband 5-15 % (compensated)
    time_constant: [0.05, 0.2]
    deadband: [0.05, 0.15]
    pendulum_damping: [0.15, 0.6]
    max_acceleration_factor: [1.5, 3.0]
    command_delay: [0.0, 0.03]
    plant_spread: {time_constant: 0.03, command_delay: 0.01, deadband: 0.03, max_acceleration_factor: 0.3, pendulum_damping: 0.1}   # the crane within these of the filter's model
