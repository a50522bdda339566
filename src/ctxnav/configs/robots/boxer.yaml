# Clearpath Boxer as the paper's Gazebo runs used it (costmap_2d footprint, move_base limits).
# base_link sits on the wheel axle: the body reaches 0.525 m ahead and 0.22 m behind it, 0.275 m to each side.
# The front lidar's mount point (0.44 m ahead of base_link) comes from a public Boxer URDF.
version: 1
name: boxer
description: Clearpath Boxer (0.745 x 0.55 m, front lidar 720 beams over 270 degrees)
footprint: [[-0.220, -0.275], [-0.220, 0.275], [0.525, 0.275], [0.525, -0.275]]
lidar:
  frame: front_laser
  topic: front/scan
  pose: [0.44, 0.0, 0.0]
  beams: 720
  fov_rad: 4.71238898038469
  range_min_m: 0.05
  range_max_m: 25.0
limits:
  max_vel_x: 1.0
  min_vel_x: -1.0
  max_vel_theta: 1.0
  acc_lim_x: 1.0
  acc_lim_theta: 1.0
