# The paper's scene (a floor and one box between the start and the goal, a tilting SICK
# LMS511-class scanner on a mast) with a steel beam across the yard whose underside is 2.90 m
# high: above the mast scanner's highest line, so that scanner never observes it.
scene:
  name: paper_beam
  objects:
    - name: floor
      type: box
      size: [40.0, 40.0, 0.10]
      pose: {xyz: [0.0, 0.0, -0.05]}
    - name: obstacle
      type: box
      size: [1.0, 1.0, 1.5]
      pose: {xyz: [3.3, 0.0, 0.75]}
    - name: beam                     # a steel beam across the yard, its underside 2.90 m high:
      type: box                      # above the mast scanner's highest line (tilt from -5 deg)
      size: [0.30, 4.6, 0.30]
      pose: {xyz: [1.8, 0.3, 3.05]}
  scanner:
    # On a 2.4 m mast beyond the obstacle's far left corner, looking at it; the tilt sweeps the
    # scan plane from just above horizontal down to 60 degrees. The faces towards the crane (-x)
    # and to the right (-y), and the floor behind them, stay unseen: the paper's shadow.
    pose: {xyz: [5.6, 2.6, 2.4], rpy: [0.0, 0.0, -2.295]}
    optical_offset: [0.0, 0.0, 0.1]
    angular_resolution_deg: 0.25   # the paper's setting
    field_of_view_deg: 190         # LMS511 aperture
    scan_rate_hz: 25               # the paper's setting
    tilt_rate_deg_s: 5             # the paper: ~5 deg/s -> 0.2 deg between lines
    tilt_start_deg: -5
    tilt_end_deg: 60
    min_range: 0.7                 # LMS511 data sheet: working range from 0.7 m
    max_range: 80
    range_noise_sigma: 0.006       # statistical error, ~6 mm at 1-10 m
    range_resolution: 0.001
    seed: 1
  processing:
    # Every watched link's reach, floor included: beyond it nothing is mapped, and its faces are a
    # wall for the links (docs/unknown_space.md).
    working_area: {min: [-0.8, -2.0, -0.04], max: [5.3, 2.6, 4.0]}
    min_spacing: 0.03              # the paper: no two points within 3 cm
    octomap_resolution: 0.05
    self_filter_radius: 0.08
  # The crane's slewing column and its surroundings, which no scanner on the crane can see behind
  # the column: the site keeps them clear (the live map takes them as free; docs/perception.md).
  declared_free:
    - {min: [-0.7, -0.7, 0.06], max: [0.7, 0.7, 2.3]}
