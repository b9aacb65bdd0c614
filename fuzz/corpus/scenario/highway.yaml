# Highway loop (a stadium: two 250 m straights, 80 m radius curves, 1 km of road), two lanes per
# direction, guard rails, noise barriers, an open stretch and a tunnel. Drive 1 ("february")
# builds the map in snow; drive 2 ("june") is the test drive on the other lane, in the rain on a
# wet road, after parked structures changed. Units: metres, seconds; strengths 0..1.
name: highway
seed: 1
route: {type: stadium, a_m: 250, radius_m: 80}
road: {lanes_per_direction: 2, lane_width_m: 3.5, shoulder_m: 2.5, parking_m: 0, sidewalk_m: 0}
objects:
  buildings: 0.8
  poles: 2.5
  sign_posts: 1.0
  trees: 3.0
  bushes: 3.0
  parked_cars: 0
  moving_cars: 10
  pedestrians: 0
  guard_rails: true
  noise_barrier_fraction: 0.35
  fence_fraction: 0.3
stretches: {open: [0.05, 0.2], tunnel: [0.55, 0.62]}
lidar: {model: vls128, rate_hz: 10, max_range_m: 120, range_noise_m: 0.02}
gnss: {ppk_rate_hz: 10, ppk_sigma_m: 0.02, online_rate_hz: 5, online_sigma_m: 0.3}
drives:
  - name: february
    duration_s: 53
    speed_mps: 20
    lateral_offset_m: -5.25
    weather: {snow: 0.3}
  - name: june
    duration_s: 50
    speed_mps: 21
    lateral_offset_m: -1.75
    start_s_m: 20
    weather: {rain: 0.2, wet_road: 0.5}
    changes: {parked_cars_moved: true, vegetation_scale: 1.25, structures_added: 2, structures_removed: 2}
