# The mixed family on the PATU 655-like crane: boxes, a pole, goals beside them and back.
family:
  name: patu655_mixed
  base: ../patu655.yaml
  backend: dualtree                # the production backend (paper.yaml keeps the paper's eobb)
  seed: 1
  region:
    radius: [3.4, 5.6]
    tcp_height: [1.2, 2.6]
    start_slew_deg: [-180, 180]
    obstacle_angle_deg: [25, 80]
    working_area: {min: [-6.8, -6.8, 0.0], max: [6.8, 6.8, 5.2]}   # the bottom face is the floor's top: the ground where it is
  start: {random: true, clearance: 0.6}
  obstacles:
    - {kind: box, count: [1, 2], size_x: [0.5, 1.8], size_y: [0.5, 1.8], height: [0.5, 2.0], yaw_deg: [-90, 90]}
    - {kind: pole, count: [0, 1], radius: [0.08, 0.2], height: [5.5, 7.0]}
  goals: {count: [1, 2], placement: beside, distance: [0.7, 1.5], time_limit: 80, return_to_start: true}
  scanner: {mount: mast, mast_height: 4.5, mast_distance: 1.5, offset: [0.5, 0.5, 0.3], heading_deg: 15, dropout: [0.0, 0.1], outliers: [0.0, 0.002]}
  processing: {outlier_radius: 0.15, outlier_min_neighbours: 2}   # drops the spurious echoes (a surface has more)
  hydraulics:                      # the ranges of valve-controlled loader cranes: lag 0.05-0.2 s, deadband 5-15 % (compensated)
    time_constant: [0.05, 0.2]
    deadband: [0.05, 0.15]
    pendulum_damping: [0.15, 0.6]
    max_acceleration_factor: [1.5, 3.0]
    command_delay: [0.0, 0.03]
    plant_spread: {time_constant: 0.03, command_delay: 0.01, deadband: 0.03, max_acceleration_factor: 0.3, pendulum_damping: 0.1}   # the crane within these of the filter's model
