# The 16 local-planner configurations of SPEC §5 (names as in the paper's replication package).
# Each entry: planner (dwa | teb) and params with ROS parameter names; unnamed parameters keep the
# planner's defaults. Users add or override configurations with YAML files of this same format.
# DWA path/goal biases: the sim_time 1.0 configurations use 48/16 instead of dwa_local_planner's 32/24, the
# sim_time 1.7 ones 40/20. The goal critic pulls trajectory ends across the inside of the plan's bends, and
# with the 0.55 m wide footprint that corner cutting ends next to the obstacle the plan bends round; but the
# 1.7 s rollouts end further ahead, where a strong path critic penalises speed in every bend and the robot
# crawls. Measured per group over 4 corridor types x 10 held-out seeds (10-19), without the contact margin,
# reached of 160: sim_time 1.0: 153 at 48/16, 129 at 32/24; sim_time 1.7: 140 at 32/24, 134 at 40/20, 116 at
# 48/16. With DWA's contact_margin 0.05 (reached of 416 sweep missions, seeds 0-9 + store / of 320 held-out):
# sim_time 1.7 at 40/20: 405 / 315, at 32/24: 399 / 316; no collision in either.
# The v2 sim_time 1.0 pair (0.6 m/s, 1 s rollouts) uses 64/28: they failed most (7 % of missions, all but a few
# timeouts 1-3 m short of the goal). Tuned on seeds 0-19 over 12 settings (154/160 at 48/16, 159/160 at 64/28),
# checked on seeds 20-49: 226/240 at 48/16, 238/240 at 64/28, 5 s faster. The v1 pair stays at 48/16 (158/160,
# against 155 at 64/28) and the sim_time 1.7 ones at 40/20 (318/320 at 40/20, 48/24 and 56/28 alike).
version: 1
configurations:
  dwa_v1_a0_b0:
    planner: dwa
    params: {max_vel_x: 0.8, sim_time: 1.0, scaling_speed: 1.0, vx_samples: 5, vth_samples: 10, path_distance_bias: 48.0, goal_distance_bias: 16.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  dwa_v1_a0_b1:
    planner: dwa
    params: {max_vel_x: 0.8, sim_time: 1.0, scaling_speed: 0.25, vx_samples: 5, vth_samples: 10, path_distance_bias: 48.0, goal_distance_bias: 16.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  dwa_v1_a1_b0:
    planner: dwa
    params: {max_vel_x: 0.8, sim_time: 1.7, scaling_speed: 1.0, vx_samples: 5, vth_samples: 10, path_distance_bias: 40.0, goal_distance_bias: 20.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  dwa_v1_a1_b1:
    planner: dwa
    params: {max_vel_x: 0.8, sim_time: 1.7, scaling_speed: 0.25, vx_samples: 5, vth_samples: 10, path_distance_bias: 40.0, goal_distance_bias: 20.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  dwa_v2_a0_b0:
    planner: dwa
    params: {max_vel_x: 0.6, sim_time: 1.0, scaling_speed: 1.0, vx_samples: 5, vth_samples: 10, path_distance_bias: 64.0, goal_distance_bias: 28.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  dwa_v2_a0_b1:
    planner: dwa
    params: {max_vel_x: 0.6, sim_time: 1.0, scaling_speed: 0.25, vx_samples: 5, vth_samples: 10, path_distance_bias: 64.0, goal_distance_bias: 28.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  dwa_v2_a1_b0:
    planner: dwa
    params: {max_vel_x: 0.6, sim_time: 1.7, scaling_speed: 1.0, vx_samples: 5, vth_samples: 10, path_distance_bias: 40.0, goal_distance_bias: 20.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
  dwa_v2_a1_b1:
    planner: dwa
    params: {max_vel_x: 0.6, sim_time: 1.7, scaling_speed: 0.25, vx_samples: 5, vth_samples: 10, path_distance_bias: 40.0, goal_distance_bias: 20.0, max_vel_trans: 1.0, max_vel_theta: 1.0, acc_lim_x: 1.0, acc_lim_theta: 1.0}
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
