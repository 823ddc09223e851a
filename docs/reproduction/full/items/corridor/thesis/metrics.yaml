with_correction:
  completed: true
  completion_time_s: 21.22
  min_clearance_m: 0.4
  collisions: 0
  mean_speed_narrow_mps: 0.9724717366264021
  mean_speed_wide_mps: 1.4959835640891468
  mean_speed_mps: 1.1916131633950315
  velocity_rmse_mps: 0.08097904778055855
  estimates_used_fraction: 0.9671361502347418
without_correction:
  completed: true
  completion_time_s: 21.11
  min_clearance_m: 0.4
  collisions: 0
  mean_speed_narrow_mps: 0.95671216826066
  mean_speed_wide_mps: 1.4814921596323534
  mean_speed_mps: 1.194967019280727
  velocity_rmse_mps: 0.08848916990378777
  estimates_used_fraction: 0.9386792452830188
