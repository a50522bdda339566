# Nav2's controller_server with its controller plugin named FollowPath (Nav2's default name): DWB
# (dwb_core::DWBLocalPlanner with dwb_plugins' KinematicsHandler, XYThetaIterator, StandardTrajectoryGenerator
# and dwb_critics) for the dwa configurations, teb_local_planner's ROS 2 port for the teb ones. Parameters are
# set through controller_server's parameter services as "FollowPath.<name>".
# A Nav2 controller plugin's type is fixed when controller_server is configured, so this map has no
# 'select': a robot runs either the dwa or the teb configurations (restrict 'configurations' to its kind).
version: 1
name: nav2
configurations: all
planners:
  dwa:
    node: /controller_server
    prefix: FollowPath.
    parameters:
      max_vel_x: max_vel_x
      min_vel_x: min_vel_x
      max_vel_trans: max_speed_xy     # KinematicParameters: the translational speed bounds
      min_vel_trans: min_speed_xy
      max_vel_theta: max_vel_theta
      # DWA brakes with its acceleration limits; DWB has separate deceleration limits (negative values)
      acc_lim_x: [acc_lim_x, {name: decel_lim_x, factor: -1.0}]
      acc_lim_theta: [acc_lim_theta, {name: decel_lim_theta, factor: -1.0}]
      sim_time: sim_time              # StandardTrajectoryGenerator
      vx_samples: vx_samples          # XYThetaIterator
      vth_samples: vtheta_samples
      # DWA weighs the path and goal distances (in cells) by resolution × bias (dwa_planner.cpp sets
      # path_costs_/alignment_costs_ to resolution·path_distance_bias and goal_costs_/goal_front_costs_ to
      # resolution·goal_distance_bias); DWB's map-grid critics multiply the same cell distances by their
      # scale alone. The factor is the local costmap resolution: 0.05 m is Nav2's default, put your own.
      path_distance_bias:
        - {name: PathDist.scale, factor: 0.05}
        - {name: PathAlign.scale, factor: 0.05}
      goal_distance_bias:
        - {name: GoalDist.scale, factor: 0.05}
        - {name: GoalAlign.scale, factor: 0.05}
      # no DWB equivalent: DWA's obstacle critic scales the footprint above scaling_speed, DWB's
      # ObstacleFootprint/BaseObstacle critics never scale it; configurations differing only in
      # scaling_speed are the same controller on Nav2
      scaling_speed: null
  teb:
    node: /controller_server
    prefix: FollowPath.
    parameters:                       # teb_local_planner (ROS 2) TebConfig::declareParameters: flat names
      max_vel_x: max_vel_x
      max_vel_theta: max_vel_theta
      acc_lim_x: acc_lim_x
      acc_lim_theta: acc_lim_theta
      weight_obstacle: weight_obstacle
      inflation_dist: inflation_dist
      min_obstacle_dist: min_obstacle_dist
