# vins-drt configuration for sequences written by `vins sim` (EuRoC-like camera and IMU).
# The camera calibration is read from the simulated dataset's own cam0/sensor.yaml.
camera: from_dataset

# The simulator's true ADIS16448 densities, slightly inflated.
imu:
  acc_n: 0.004     # [m/s^2/sqrt(Hz)]
  gyr_n: 0.0003    # [rad/s/sqrt(Hz)]
  acc_w: 0.006     # [m/s^3/sqrt(Hz)]
  gyr_w: 4.0e-5    # [rad/s^2/sqrt(Hz)]
  g_norm: 9.81     # [m/s^2]

tracker:
  max_features: 150
  min_distance_px: 30

window:
  window_size: 10
  keyframe_parallax_px: 10

solver:
  max_iterations: 8
  max_solver_time_s: 0   # iteration limit only: same input, same output

initializer:
  method: drt_tight

output:
  formats: [tum, csv]
  write_plot: true
