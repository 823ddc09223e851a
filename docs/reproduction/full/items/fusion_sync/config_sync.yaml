mode: sync
duration_s: 30.0
dt_imu: 0.1
dt_vision: 0.1
sigma_acc: 0.2
sigma_euler:
- 0.02
- 0.03
- 0.01
euler:
- 0.0
- 0.5235987755982988
- 0.0
sigma_v_min: 0.001
sigma_v_max: 0.004
vision_bias: 0.0003
radius: 1.5
tilt: 0.3490658503988659
target:
- 1.5
- 3.0
- 0.0
runs: 50
seed: 0
dropout: 0.0
rho_step: 0.01
sckf_bias_prior_std: 0.0003
sckf_known_bias_std: 1.0e-05
sckf_velocity_std: 0.001
