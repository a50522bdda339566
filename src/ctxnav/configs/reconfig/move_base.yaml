# ROS 1 move_base (navigation 1.16) with dwa_local_planner and teb_local_planner, as the paper's robot ran.
# ctxnav's configurations use ROS 1 parameter names, so every parameter keeps its name. A switch between
# planner kinds also sets move_base's base_local_planner, which makes move_base reload its local planner
# plugin (MoveBase::reconfigureCB); the planner's parameters are sent first so the new plugin starts with them.
version: 1
name: move_base
configurations: all
planners:
  dwa:
    node: /move_base/DWAPlannerROS
    select:
      node: /move_base
      parameters: {base_local_planner: dwa_local_planner/DWAPlannerROS}
    parameters:
      max_vel_x: max_vel_x
      min_vel_x: min_vel_x
      max_vel_trans: max_vel_trans
      min_vel_trans: min_vel_trans
      max_vel_theta: max_vel_theta
      acc_lim_x: acc_lim_x
      acc_lim_theta: acc_lim_theta
      sim_time: sim_time
      vx_samples: vx_samples
      vth_samples: vth_samples
      path_distance_bias: path_distance_bias
      goal_distance_bias: goal_distance_bias
      scaling_speed: scaling_speed
  teb:
    node: /move_base/TebLocalPlannerROS
    select:
      node: /move_base
      parameters: {base_local_planner: teb_local_planner/TebLocalPlannerROS}
    parameters:
      max_vel_x: max_vel_x
      max_vel_theta: max_vel_theta
      acc_lim_x: acc_lim_x
      acc_lim_theta: acc_lim_theta
      weight_obstacle: weight_obstacle
      inflation_dist: inflation_dist
      min_obstacle_dist: min_obstacle_dist
