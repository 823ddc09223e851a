with_correction:
  completed: true
  completion_time_s: 26.650000000000002
  min_clearance_m: 0.20000000000000007
  collisions: 0
  mean_speed_narrow_mps: 0.9517171490969981
  mean_speed_wide_mps: 0.9111402699278539
  mean_speed_mps: 0.958618214884585
  velocity_rmse_mps: 0.08645663620982355
  estimates_used_fraction: 0.9176029962546817
without_correction:
  completed: true
  completion_time_s: 26.38
  min_clearance_m: 0.20000000000000007
  collisions: 0
  mean_speed_narrow_mps: 0.9448421903106397
  mean_speed_wide_mps: 0.912270796231453
  mean_speed_mps: 0.9650523568808721
  velocity_rmse_mps: 0.08791704097947751
  estimates_used_fraction: 0.9431818181818182
