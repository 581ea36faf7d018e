# A forestry crane's yard for the PATU 655-like crane (models/patu655): a stack of cut logs standing in
# the crane's swing between the start and the goal, and a stump beside it, scanned by the same
# tilting LMS511-class scanner on a mast at the yard's edge. Meters, degrees where a key says so.
scene:
  name: forest_yard
  objects:
    - name: ground
      type: box
      size: [40.0, 40.0, 0.10]
      pose: {xyz: [0.0, 0.0, -0.05]}
    - name: log_stack
      type: box
      size: [1.0, 1.1, 1.3]
      pose: {xyz: [3.7, 0.25, 0.65], rpy: [0.0, 0.0, 0.2]}
    - name: stump
      type: cylinder
      radius: 0.25
      length: 0.7
      pose: {xyz: [3.6, -1.9, 0.35]}
  scanner:
    pose: {xyz: [7.4, 2.8, 2.6], rpy: [0.0, 0.0, -2.6]}
    optical_offset: [0.0, 0.0, 0.1]
    angular_resolution_deg: 0.25
    field_of_view_deg: 190
    scan_rate_hz: 25
    tilt_rate_deg_s: 5
    tilt_start_deg: -5
    tilt_end_deg: 60
    min_range: 0.7
    max_range: 80
    range_noise_sigma: 0.006
    range_resolution: 0.001
    seed: 1
  processing:
    # Every watched link's reach, floor included: beyond it nothing is mapped, and its faces are a
    # wall for the links (docs/unknown_space.md).
    working_area: {min: [-1.0, -3.0, -0.04], max: [6.8, 3.4, 5.0]}
    min_spacing: 0.03
    octomap_resolution: 0.05
    self_filter_radius: 0.08
