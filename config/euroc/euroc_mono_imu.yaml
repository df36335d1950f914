# vins-drt configuration for EuRoC MAV (cam0 + ADIS16448), monocular + IMU.
# Units are in the key names or in config/README.md; every key not given takes its default.

# cam0 of the EuRoC VI-Sensor (from mav0/cam0/sensor.yaml). Use `camera: from_dataset`
# instead of this section to read the calibration from the dataset folder.
camera:
  width: 752
  height: 480
  distortion_model: radial-tangential
  intrinsics: [458.654, 457.296, 367.215, 248.375]  # fu, fv, cu, cv [px]
  distortion: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]  # k1, k2, p1, p2
  T_b_c: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
          0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
          -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
          0.0, 0.0, 0.0, 1.0]  # camera pose in body (T_BS), row-major

# ADIS16448 continuous-time noise densities, inflated for unmodelled effects (vibration,
# temperature) as EuRoC users commonly do.
imu:
  acc_n: 0.04     # [m/s^2/sqrt(Hz)]
  gyr_n: 0.002    # [rad/s/sqrt(Hz)]
  acc_w: 0.0004   # [m/s^3/sqrt(Hz)]
  gyr_w: 2.0e-5   # [rad/s^2/sqrt(Hz)]
  g_norm: 9.81007 # [m/s^2]

tracker:
  max_features: 150
  min_distance_px: 30
  ransac_threshold_px: 1.0
  equalize: true
  publish_rate_hz: 0   # 0 = every camera frame

window:
  window_size: 10
  keyframe_parallax_px: 10

solver:
  max_iterations: 8
  max_solver_time_s: 0      # 0 = iteration limit only (deterministic); > 0 trades bit-identical output for a time bound
  robust_loss: cauchy

calibration:
  extrinsic: fixed
  time_offset: fixed
  time_offset_s: 0.0
  rolling_shutter_readout_s: 0.0  # EuRoC's cameras are global shutter; e.g. 0.03 for a phone

initializer:
  method: drt_tight

output:
  formats: [tum, csv]
  write_plot: false
