map:
  cell_size_m: 1  # NDT map voxel edge length, metres
  min_points_per_cell: 5  # cells with fewer points are not Gaussians
  min_eigen_ratio: 0.01  # covariance eigenvalue floor relative to the largest (Magnusson 2009)
  sample_voxel_m: 0  # map builds: one sample per voxel of this edge over all scans, metres (0 = off)
map_file:
  encoding: compact  # cells on disk: compact (quantised, zstd) or raw (44 / 48 B, ROADVIEW D5.7 Eq. 8)
  mean_levels: 256  # compact: mean steps per voxel edge and axis
  eigen_steps_per_octave: 4  # compact: covariance eigenvalue steps per factor 2
  rotation_levels: 256  # compact: steps of a covariance frame quaternion component
  cells_per_block: 65536  # compact: cells compressed together
  zstd_level: 19  # compact: zstd compression level, 1..22
source:
  voxel_m: 0.1  # averaging voxel filter of P2D source points, metres (0 = off)
  cell_size_m: 2  # D2D source NDT cell size, metres
  min_range_m: 0.5  # drop points closer to the sensor, metres
  split_by_class: false  # D2D: one source NDT per semantic class of labelled scans
registration:
  max_iterations: 35  # Newton iterations at most
  translation_tolerance_m: 0.0005  # converged when a step moves less than this (metres) and...
  rotation_tolerance_rad: 0.0001  # ...turns less than this (radians)
  outlier_ratio: 0.55  # expected outlier fraction, (0, 1) (Magnusson Eq. 6.8)
  neighbourhood: 7  # P2D: target leaves visited per point: 1, 7 or 27
  d2d_neighbourhood: 27  # D2D: target leaves visited per cell: 1, 7 or 27
  d2d_match: sum  # D2D: a source cell's terms combined: sum, best or soft
  class_match: hard  # D2D on labelled cells: off, hard or soft
  max_step_m: 1  # longest translation of one step, metres
  max_step_rad: 0.1  # longest rotation of one step, radians
  armijo_c1: 0.0001  # line-search sufficient-decrease constant, (0, 0.5)
  max_line_search_steps: 10  # line-search trials per iteration
  coarse_stride: 8  # P2D: first converge on every n-th point (1 = off)
  num_threads: 1  # threads per registration call
eandt:
  cell_size_m: 1  # EA-NDT cell size: cells cover about its square of surface, m
  ground_cell_size_m: 1.5  # cell size on ground primitives, m; 0 = cell_size_m (the seed's)
  voxel_m: 0.1  # averaging voxel grid before primitive extraction, metres
  cluster_distance_m: 0.3  # instance clustering distance d_o, metres
  cluster_min_points: 10  # instance minimum points n_p
  ground_cluster_distance_m: 0.5  # d_o for ground, metres
  ground_cluster_min_points: 3000  # n_p for ground
  normal_distance_weight: 0.7853981633974483  # RANSAC normal distance weight alpha
  alpha_reading: pcl_weight  # alpha as max_angle (radians) or pcl_weight (0..1)
  plane_distance_m: 0.15  # plane distance threshold d_l, metres
  ground_plane_distance_m: 0.3  # d_l for ground, metres
  ground_area_m2: 100  # ground split into k-means++ areas of this size, m^2
  ransac_iterations: 100  # plane hypotheses per RANSAC round at most
  min_plane_points: 200  # points a plane primitive needs
  min_plane_voxels: 100  # voxels a plane primitive needs
  raster_m: 0.1  # raster cell of the observed-area estimate, metres
  kmeans_iterations: 10  # Lloyd iterations of k-means++
  min_points_per_cell: 5  # cells with fewer points are dropped
  min_eigen_ratio: 0.01  # covariance eigenvalue floor for registration
  seed: 1  # RANSAC and k-means++ seed
  ground_classes: [40, 44, 48, 49, 60, 72]  # SemanticKITTI ids modelled as ground
  planar_classes: [50, 51, 52, 70, 81, 99]  # ids modelled as planes
  cylindrical_classes: [71, 80]  # ids modelled as cylinders
odometry:
  max_range_m: 100  # points farther from the sensor are dropped, m
  min_range_m: 5  # points closer are dropped, m
  voxel_size_m: 0  # local map voxel, m; 0 = max_range_m / 100 (KISS-ICP)
  max_points_per_voxel: 20  # local map capacity per voxel
  max_map_age_scans: 100  # drop voxels unseen for this many scans (0 = never, KISS-ICP)
  initial_threshold_m: 2  # correspondence threshold before motion was seen, m
  min_motion_m: 0.1  # model errors below this do not adapt the threshold, m
  max_iterations: 500  # ICP iterations per scan
  convergence: 0.0001  # ICP stops when the update norm falls below this
  deskew: true  # motion-compensate scans with per-point times
  sweep_period_s: 0.1  # sweep duration, s
  drop_transient: true  # labelled scans: drop vehicles, people, outliers
  vertical_correction_deg: 0  # raise elevations by this (KITTI HDL-64E: 0.205), deg
loops:
  search_radius_m: 25  # loop candidates closer than this, m
  min_time_gap_s: 20  # ... and at least this far apart in time, s
  candidate_stride: 10  # one query scan every this many scans
  submap_half_width: 5  # scans each side of a loop submap's centre
  submap_voxel_m: 0.2  # submap thinning voxel, m
  target_voxel_m: 0.5  # voxel of the matched submap's ICP map, m
  icp_thresholds_m: [1, 0.3, 0.1]  # ICP thresholds sigma, coarse to fine, m
  overlap_distance_m: 0.3  # acceptance: a query point this close to a matched one overlaps, m
  min_overlap: 0.5  # acceptance: share of query points that overlap
  max_correction_m: 3  # acceptance: largest correction of the guess, m
  max_correction_deg: 10  # acceptance: largest correction of the guess, deg
  sigma_m: 0.05  # loop edge sigma, translation, m
  sigma_deg: 0.1  # loop edge sigma, rotation, deg
georef:
  odometry_covariance_scale: 1  # odometry edges: ICP covariance multiplied by this
  odometry_min_sigma_m: 0.001  # odometry edge sigma floor, translation, m
  odometry_min_sigma_deg: 0.01  # odometry edge sigma floor, rotation, deg
  gyro_sigma_deg: 0  # gyro edges between consecutive scans (sigma, deg; 0 = none)
  gnss_min_sigma_m: 0.01  # GNSS prior sigma floor, m
  gnss_vertical_factor: 1.5  # GNSS priors: vertical sigma = this x the fix's sigma
  start_attitude_sigma_deg: 0.5  # GNSS/INS attitude of the first scan, sigma; held only where the fixes lie on a line, deg
  gnss_huber_sigmas: 3  # GNSS priors: Huber kink, sigmas
  loop_cauchy: 1  # loop edges: Cauchy scale, whitened units
  graph_max_iterations: 100  # pose graph solver iterations
  loop_closures: true  # search and verify loop closures
  heading_time_constant_s: 5  # GNSS/INS: heading filter time constant, s
  gnss_deskew_window_s: 0.5  # deskew from GNSS: velocity central-difference half window, s
  gnss_deskew_max_sigma_mps: 0  # deskew from GNSS only where the velocity's sigma is below this, m/s (0 = never)
ndtom:
  resolution_m: 0.4  # voxel edge, m (map update: the map's cell size)
  max_points: 10000  # adaptation cap M of Saarinen et al. (IROS 2013) Eq. 3, points
  clamp_logodds: 250  # occupancy clamping: |log-odds| limit
  p_hit: 0.6  # occupancy probability of an end-point cell, per point
  beta: 0.45  # Saarinen et al. (IROS 2013) Eq. 8: evidence for an empty cell without Gaussian, per point
  eta: 0.3  # Saarinen et al. (IROS 2013) Eq. 8: scaling of the Gaussian-cell evidence, (0, 0.5]
  sensor_sigma_m: 0.1  # Saarinen et al. (IROS 2013) Eq. 7 sensor noise sigma_s, m
  max_range_m: 0  # longer rays only clear space up to this, m (0 = no limit)
  end_guard_m: 3  # no free evidence for Gaussians this close before the end point, m (0 = paper)
  ndt_sensor_model: true  # Saarinen et al. (IROS 2013) Eq. 4-8 for voxels with a Gaussian (false: beta, as an occupancy grid)
  cluster_means: true  # Saarinen et al. (IROS 2013) III-D: one ray per scan-cluster mean
  reset_logodds: 0  # a Gaussian is dropped when its voxel falls to this log-odds
update:
  prior_logodds: 20  # log-odds an old map voxel starts with
  remove_logodds: -5  # old voxels ending at or below this are removed
  add_logodds: 10  # new voxels need at least this log-odds
  min_points: 0  # points a new cell needs (0 = the map's min_points_per_cell)
  min_static_s: 2  # a new voxel must be hit over at least this span, s
  changed_l2: 0.5  # kept voxels below this L2 similarity count as changed
localmap:
  kind: sliding_window  # sliding_window | keyframes: the local map D2D odometry registers to
  window_scans: 40  # sliding window: scans kept (0 = a growing map)
  keyframe_distance_m: 10  # keyframes: new one after this travel, m
  keyframe_angle_deg: 30  # keyframes: ... or this heading change, deg
  active_radius_m: 60  # keyframes: submaps further away are dropped, m
  max_submaps: 12  # keyframes: at most this many submaps kept
  drop_transient: true  # labelled scans: drop vehicles, people, moving-* and outliers
  velocity_gain: 0.5  # weight of the newest motion in the smoothed velocity, (0, 1]
  max_correction_m: 2  # registrations moving the prediction further are rejected, m
  max_correction_deg: 10  # ... or rotating it further, deg
localization:
  drop_dynamic: true  # labelled scans: drop vehicles, people, moving-* and outliers
  deskew: true  # undo the motion distortion with the predicted motion
  sweep_period_s: 0.1  # lidar revolution time (deskew), s
  velocity_gain: 0.5  # weight of the newest motion in the smoothed velocity, (0, 1]
  min_correspondence_ratio: 0.3  # judgement: matched terms per source element at least
  min_score_ratio: 0.5  # judgement: a tracked fit scores at least this share of the recent median (0 = off)
  score_window: 10  # judgement: tracked scans in that median
  min_inlier_share: 0.6  # judgement: share of the scan's points on map surfaces at the result at least (0 = off)
  first_scan_yaw_step_deg: 45  # until a scan is accepted, a failed scan is tried from its start turned by each multiple of this yaw (0 = off)
  turned_start_every: 10  # the turned starts on the first scan and every N-th after it until one is accepted
  max_correction_m: 2  # judgement: largest move of the prediction, m
  max_rotation_correction_deg: 6  # judgement: largest turn of the prediction, deg
  init_max_correction_m: 5  # judgement, first scan: largest move of the start, m
  init_max_rotation_correction_deg: 15  # judgement, first scan: largest turn of the start, deg
  gnss_gate_m: 5  # a prediction this far from the GNSS fix is re-seeded from it, m
  gnss_outlier_fixes: 3  # after an accepted scan a fix that far off is not used, unless this many in a row are
  gyro_spike_radps: 1  # a gyro sample this far from its neighbours' median is replaced by it, rad/s
  gyro_gate_deg: 15  # a gyro rotation this far from the motion model's over a scan is not used, deg
  position_sigma_floor_m: 0.02  # added in quadrature to each axis of the reported position sigma, m
  degenerate_ratio: 0.001  # degenerate flag: translation Hessian eigenvalue ratio below this
  dror_azimuth_resolution_deg: 0.2  # weather filter (DROR): the lidar's horizontal step, deg
  dror_radius_multiplier: 3  # weather filter: search radius = this x range x step
  dror_min_radius_m: 0.04  # weather filter: search radius floor, m
  dror_min_neighbours: 3  # weather filter: fewer neighbours in the radius is an outlier
  dror_max_range_m: 30  # weather filter: only returns closer than this are tested, m
