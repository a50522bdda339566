# A small, fast differential-drive robot (0.42 x 0.33 m body centred on base_link, 2 m/s), to show that a
# robot with another footprint and limits drives with its own planner parameters.
version: 1
name: compact
description: compact diff-drive robot (0.42 x 0.33 m, 2 m/s, 360-beam 270-degree lidar)
footprint: [[-0.21, -0.165], [-0.21, 0.165], [0.21, 0.165], [0.21, -0.165]]
lidar:
  frame: base_scan
  topic: scan
  pose: [0.12, 0.0, 0.0]
  beams: 360
  fov_rad: 4.71238898038469
  range_min_m: 0.05
  range_max_m: 12.0
limits:
  max_vel_x: 2.0
  min_vel_x: -0.5
  max_vel_theta: 3.0
  acc_lim_x: 2.5
  acc_lim_theta: 3.2
