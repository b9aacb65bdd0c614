# Suburban block (a rounded rectangle 150 m x 100 m, 12 m corner radius): one lane per direction,
# parking lanes with parked cars, sidewalks with pedestrians, buildings, poles, signs and trees.
# Drive 2 comes back months later: cars moved, trees grown, two houses built, two demolished.
name: suburban
seed: 1
route: {type: block, a_m: 150, b_m: 100, radius_m: 12}
road: {lanes_per_direction: 1, lane_width_m: 3.5, shoulder_m: 0.5, parking_m: 2.5, sidewalk_m: 3}
objects:
  buildings: 6
  poles: 3
  sign_posts: 2
  trees: 4
  bushes: 3
  parked_cars: 5
  moving_cars: 6
  pedestrians: 12
  guard_rails: false
  noise_barrier_fraction: 0
  fence_fraction: 0.3
stretches: {open: [], tunnel: []}
lidar: {model: vls128, rate_hz: 10, max_range_m: 120, range_noise_m: 0.02}
gnss: {ppk_rate_hz: 10, ppk_sigma_m: 0.02, online_rate_hz: 5, online_sigma_m: 0.5}
drives:
  - name: february
    duration_s: 62
    speed_mps: 10
    lateral_offset_m: -1.75
    weather: {snow: 0.5}
  - name: june
    duration_s: 52
    speed_mps: 10.5
    lateral_offset_m: -1.5
    start_s_m: 10
    weather: {fog: 0.3}
    changes: {parked_cars_moved: true, vegetation_scale: 1.3, structures_added: 2, structures_removed: 2}
