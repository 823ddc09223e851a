radius: 0.05
max_range: 3.0
mass: 0.5
inertia: 0.0025
k_p: 8.0
k_d: 3.6
k_r: 2.25
k_omega: 0.135
vision_rate: 65.0
attitude_rate: 1000.0
delay: 0.0
noise: 0.0
initial_error: 0.1
tracker: false
image_noise: 2.0
tracker_noise_px: 0.3
background: hubble_deep_field
start:
- -0.25
- 1.6
pickup:
- 0.0
- 0.6
finish:
- 0.25
- 1.6
segment_time: 2.0
hold: 1.0
max_pitch_deg: null
half_fov_deg: null
hover:
- 0.0
- 1.0
hover_time: 5.0
target_amplitude: 0.2
target_frequency: 0.2
converge_tol: 0.01
seed: 0
