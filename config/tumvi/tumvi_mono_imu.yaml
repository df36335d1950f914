# vins-drt configuration for the TUM VI benchmark (cam0 + Bosch BMI160), monocular + IMU, on its
# 512x512 EuRoC/ASL exports (dataset-<name>_512_16; 16-bit images are read as their high byte).
# The calibration is the dataset's published one: cam0 of its Kalibr camchain-imucam (equidistant
# fisheye; T_cam_imu inverted into T_b_c) and the noise densities of its imu_config. TUM VI's
# cameras are global shutter and hardware-synchronized with the IMU (time offset 0). Checked on
# `vins sim` sequences rendered through this camera (tests/app/tumvi_config_test.cpp), not on
# a real TUM VI recording: none is on this project's machines.
camera:
  width: 512
  height: 512
  distortion_model: equidistant
  intrinsics: [190.97847715128717, 190.9733070521226, 254.93170605935475, 256.8974428996504]  # fu, fv, cu, cv [px]
  distortion: [0.0034823894022493434, 0.0007150348452162257, -0.0020532361418706202,
               0.00020293673591811182]  # k1, k2, k3, k4
  T_b_c: [-0.9995250378696743, 0.0075019185074052044, -0.02989013031643309, 0.045574835649698026,
          0.029615343885863205, -0.03439736061393144, -0.998969345370175, -0.07116180183799704,
          -0.008522328211654736, -0.9993800792498829, 0.03415885127385616, -0.04468125411714437,
          0.0, 0.0, 0.0, 1.0]  # camera pose in body (IMU), row-major

# BMI160 densities from TUM VI's imu_config (acc 0.0028, gyro 0.00016, random walks 0.00086 and
# 2.2e-5), the white noise inflated ten times for unmodelled effects, as VIO configs usually do.
imu:
  acc_n: 0.028    # [m/s^2/sqrt(Hz)]
  gyr_n: 0.0016   # [rad/s/sqrt(Hz)]
  acc_w: 0.00086  # [m/s^3/sqrt(Hz)]
  gyr_w: 2.2e-5   # [rad/s^2/sqrt(Hz)]
  g_norm: 9.81    # [m/s^2]

tracker:
  max_features: 150
  min_distance_px: 25
  ransac_threshold_px: 1.0
  equalize: true

window:
  window_size: 10
  keyframe_parallax_px: 10

solver:
  robust_loss: cauchy

calibration:
  extrinsic: fixed
  time_offset: fixed
  time_offset_s: 0.0

initializer:
  method: drt_tight

output:
  formats: [tum, csv]
