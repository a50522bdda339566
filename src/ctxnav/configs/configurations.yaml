# The 16 local-planner configurations of the paper, named as in its replication package, with the values
# of that package's per-configuration move_base YAML files. Each entry: planner (dwa | teb) and params with ROS
# parameter names; unnamed parameters keep the planner's defaults (for DWA: dwa_local_planner's DWAPlanner.cfg).
# Users add or override configurations with YAML files of this same format.
version: 1
configurations:
  dwa_v1_a0_b0:
    planner: dwa
    params: {max_vel_x: 0.8, sim_time: 1.0, scaling_speed: 1.0, vx_samples: 5, vth_samples: 10, path_distance_bias: 32.0, goal_distance_bias: 24.0, min_vel_trans: 0.0, min_vel_x: -1.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  dwa_v1_a0_b1:
    planner: dwa
    params: {max_vel_x: 0.8, sim_time: 1.0, scaling_speed: 0.25, vx_samples: 5, vth_samples: 10, path_distance_bias: 32.0, goal_distance_bias: 24.0, min_vel_trans: 0.0, min_vel_x: -1.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  dwa_v1_a1_b0:
    planner: dwa
    params: {max_vel_x: 0.8, sim_time: 1.7, scaling_speed: 1.0, vx_samples: 5, vth_samples: 10, path_distance_bias: 32.0, goal_distance_bias: 24.0, min_vel_trans: 0.0, min_vel_x: -1.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  dwa_v1_a1_b1:
    planner: dwa
    params: {max_vel_x: 0.8, sim_time: 1.7, scaling_speed: 0.25, vx_samples: 5, vth_samples: 10, path_distance_bias: 32.0, goal_distance_bias: 24.0, min_vel_trans: 0.0, min_vel_x: -1.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  dwa_v2_a0_b0:
    planner: dwa
    params: {max_vel_x: 0.6, sim_time: 1.0, scaling_speed: 1.0, vx_samples: 5, vth_samples: 10, path_distance_bias: 32.0, goal_distance_bias: 24.0, min_vel_trans: 0.0, min_vel_x: -1.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  dwa_v2_a0_b1:
    planner: dwa
    params: {max_vel_x: 0.6, sim_time: 1.0, scaling_speed: 0.25, vx_samples: 5, vth_samples: 10, path_distance_bias: 32.0, goal_distance_bias: 24.0, min_vel_trans: 0.0, min_vel_x: -1.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  dwa_v2_a1_b0:
    planner: dwa
    params: {max_vel_x: 0.6, sim_time: 1.7, scaling_speed: 1.0, vx_samples: 5, vth_samples: 10, path_distance_bias: 32.0, goal_distance_bias: 24.0, min_vel_trans: 0.0, min_vel_x: -1.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  dwa_v2_a1_b1:
    planner: dwa
    params: {max_vel_x: 0.6, sim_time: 1.7, scaling_speed: 0.25, vx_samples: 5, vth_samples: 10, path_distance_bias: 32.0, goal_distance_bias: 24.0, min_vel_trans: 0.0, min_vel_x: -1.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  teb_v1_a0_b0:
    planner: teb
    params: {max_vel_x: 0.8, weight_obstacle: 50.0, inflation_dist: 0.3, min_obstacle_dist: 0.3, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  teb_v1_a0_b1:
    planner: teb
    params: {max_vel_x: 0.8, weight_obstacle: 50.0, inflation_dist: 0.4, min_obstacle_dist: 0.3, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  teb_v1_a1_b0:
    planner: teb
    params: {max_vel_x: 0.8, weight_obstacle: 80.0, inflation_dist: 0.3, min_obstacle_dist: 0.3, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  teb_v1_a1_b1:
    planner: teb
    params: {max_vel_x: 0.8, weight_obstacle: 80.0, inflation_dist: 0.4, min_obstacle_dist: 0.3, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  teb_v2_a0_b0:
    planner: teb
    params: {max_vel_x: 0.6, weight_obstacle: 50.0, inflation_dist: 0.3, min_obstacle_dist: 0.3, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  teb_v2_a0_b1:
    planner: teb
    params: {max_vel_x: 0.6, weight_obstacle: 50.0, inflation_dist: 0.4, min_obstacle_dist: 0.3, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  teb_v2_a1_b0:
    planner: teb
    params: {max_vel_x: 0.6, weight_obstacle: 80.0, inflation_dist: 0.3, min_obstacle_dist: 0.3, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  teb_v2_a1_b1:
    planner: teb
    params: {max_vel_x: 0.6, weight_obstacle: 80.0, inflation_dist: 0.4, min_obstacle_dist: 0.3, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
