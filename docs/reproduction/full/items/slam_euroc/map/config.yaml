subsampling:
  enabled: true
  cell_rows: 40
  cell_cols: 40
  step_rows_near: 5
  step_rows_far: 10
  step_cols_near: 10
  step_cols_far: 20
  z_min: 0.5
  z_max: 4.0
rate:
  enabled: true
  f_min: 10.0
  f_max: 20.0
  v_max: 0.6
  w_max: 1.0
  k: 5
  law: motion
occupancy:
  source: subsampled
  resolution: 0.1
  max_range: -1.0
  prob_hit: 0.7
  prob_miss: 0.4
  clamp_min: 0.1192
  clamp_max: 0.971
  occupied_threshold: 0.5
  discretize: false
cubes:
  cube_size: 0.1
  obstacle_threshold: 10
  mark_free: true
  free_weight: 0.1
  max_range: -1.0
  vanish_distance: 0.0
  vanish_time: 0.0
