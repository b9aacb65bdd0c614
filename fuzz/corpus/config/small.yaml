localization:
  max_correction_m: 1.5
num_threads: 2
