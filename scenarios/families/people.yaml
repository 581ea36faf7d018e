# People crossing the work while the crane runs with its own lidars and the live map: one or two
# boxes between a random start and goals behind the first, and one or two people who step into
# the working area at a random time, walk at 0.8-1.6 m/s to a point beyond the first goal, stand
# there up to 8 s, and walk on out. The crane keeps the people separation (docs/perception.md):
# it stops, waits, and goes on. docs/scene_families.md gives every key and its range.
family:
  name: people
  base: ../paper_lidar.yaml
  backend: dualtree
  seed: 1
  region:
    radius: [2.6, 4.2]
    tcp_height: [0.9, 2.0]
    start_slew_deg: [-180, 180]
    obstacle_angle_deg: [30, 90]
    working_area: {min: [-5.6, -5.6, 0.0], max: [5.6, 5.6, 4.2]}
  start: {random: true, clearance: 0.5}
  obstacles:
    - {kind: box, count: [1, 2], size_x: [0.4, 1.2], size_y: [0.4, 1.2], height: [0.5, 1.4], yaw_deg: [-90, 90]}
  goals: {count: [1, 2], placement: behind, distance: [0.6, 1.3], time_limit: 90}
  people: {count: [1, 2], speed: [0.8, 1.6], appear: [0, 20], stand: [0, 8], beyond: [1.0, 2.0]}
  hydraulics:
    plant_spread: {time_constant: 0.03, command_delay: 0.01, deadband: 0.03, max_acceleration_factor: 0.3, pendulum_damping: 0.1}   # the crane within these of the filter's model
