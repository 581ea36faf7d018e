# Everything at once: boxes, a pole, goals beside them and back to the start, a noisier scan
# (dropouts and spurious short echoes).
family:
  name: mixed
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
    - {kind: box, count: [1, 2], size_x: [0.4, 1.4], size_y: [0.4, 1.4], height: [0.5, 1.8], yaw_deg: [-90, 90]}
    - {kind: pole, count: [0, 1], radius: [0.05, 0.12], height: [4.5, 6.0]}
  goals: {count: [1, 2], placement: beside, distance: [0.6, 1.3], time_limit: 60, return_to_start: true}
  scanner: {mount: mast, mast_height: 4.5, mast_distance: 1.5, offset: [0.5, 0.5, 0.3], heading_deg: 15, dropout: [0.0, 0.1], outliers: [0.0, 0.002]}
  processing: {outlier_radius: 0.15, outlier_min_neighbours: 2}   # drops the spurious echoes (a surface has more)
  hydraulics:                      # the ranges of valve-controlled loader cranes: lag 0.05-0.2 s, deadband 5-15 % (compensated)
    time_constant: [0.05, 0.2]
    deadband: [0.05, 0.15]
    pendulum_damping: [0.15, 0.6]
    max_acceleration_factor: [1.5, 3.0]
    command_delay: [0.0, 0.03]
    plant_spread: {time_constant: 0.03, command_delay: 0.01, deadband: 0.03, max_acceleration_factor: 0.3, pendulum_damping: 0.1}   # the crane within these of the filter's model
