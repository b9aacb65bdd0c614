map:
  cell_size_m: 1  # NDT map voxel edge length, metres
  min_points_per_cell: 5  # cells with fewer points are not Gaussians
  min_eigen_ratio: 0.01  # covariance eigenvalue floor relative to the largest (Magnusson 2009)
source:
  voxel_m: 0.1  # averaging voxel filter of P2D source points, metres (0 = off)
  cell_size_m: 2  # D2D source NDT cell size, metres
  min_range_m: 0.5  # drop points closer to the sensor, metres
registration:
  max_iterations: 35  # Newton iterations at most
  translation_tolerance_m: 0.0005  # converged when a step moves less than this (metres) and...
  rotation_tolerance_rad: 0.0001  # ...turns less than this (radians)
  outlier_ratio: 0.55  # expected outlier fraction, (0, 1) (Magnusson Eq. 6.8)
  neighbourhood: 7  # P2D: target leaves visited per point: 1, 7 or 27
  d2d_neighbourhood: 27  # D2D: target leaves visited per cell: 1, 7 or 27
  max_step_m: 1  # longest translation of one step, metres
  max_step_rad: 0.1  # longest rotation of one step, radians
  armijo_c1: 0.0001  # line-search sufficient-decrease constant, (0, 0.5)
  max_line_search_steps: 10  # line-search trials per iteration
  coarse_stride: 8  # P2D: first converge on every n-th point (1 = off)
  num_threads: 1  # threads per registration call
