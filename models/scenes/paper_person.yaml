# The paper's scene with a person walking into the working area beside the crane's first goal,
# standing there for 7 s and leaving again, in the lidars' and the mast scanner's view.
scene:
  name: paper_person
  objects:
    - name: floor
      type: box
      size: [40.0, 40.0, 0.10]
      pose: {xyz: [0.0, 0.0, -0.05]}
    - name: obstacle
      type: box
      size: [1.0, 1.0, 1.5]
      pose: {xyz: [3.3, 0.0, 0.75]}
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
  moving:
    - name: worker
      kind: person                  # 0.5 x 0.3 x 1.8 m
      path:                         # in from beside the yard at 1.25 m/s, 2.2 m from the goal for 32 s, and out again
        - {t: 0, p: [4.6, -2.6, 0.0]}
        - {t: 2, p: [4.6, -2.6, 0.0]}
        - {t: 2.8, p: [4.6, -1.6, 0.0]}
        - {t: 35, p: [4.6, -1.6, 0.0]}
        - {t: 35.8, p: [4.6, -2.6, 0.0]}
        - {t: 37, p: [4.6, -4.0, 0.0]}
