# Nav-stack settings of the paper's ROS runs (ROS 1 melodic, navigation 1.16.7), in move_base's namespaces.
# The root is the move_base node's namespace; see ctxnav.nav.settings for the format.
move_base:
  base_global_planner: navfn/NavfnROS
  base_local_planner: dwa_local_planner/DWAPlannerROS
  controller_frequency: 20.0
  planner_frequency: 1.0
  planner_patience: 5.0
  controller_patience: 15.0      # the replication misspells the key, so the default 15 s applies
  oscillation_timeout: 0.0       # watchdog off
  oscillation_distance: 0.5
  recovery_behavior_enabled: true
  clearing_rotation_allowed: true
  conservative_reset_dist: 3.0
  # no recovery_behaviors list: move_base's default (conservative reset, rotate, aggressive reset, rotate)

local_costmap:
  global_frame: odom
  robot_base_frame: base_link
  update_frequency: 20.0
  publish_frequency: 10.0
  rolling_window: true
  width: 5.0
  height: 5.0
  resolution: 0.01
  footprint_padding: 0.01
  plugins:
    - {name: static_layer, type: "costmap_2d::StaticLayer"}
    - {name: obstacles_layer, type: "costmap_2d::ObstacleLayer"}
    - {name: inflation_layer, type: "costmap_2d::InflationLayer"}
  obstacles_layer:
    observation_sources: scan
    footprint_clearing_enabled: true
    scan: {sensor_frame: front_laser, data_type: LaserScan, topic: front/scan, marking: true, clearing: true,
           inf_is_invalid: true, obstacle_range: 2.5, raytrace_range: 3.0}
  inflation_layer: {inflation_radius: 0.2, cost_scaling_factor: 10.0}

global_costmap:
  global_frame: map
  robot_base_frame: base_link
  update_frequency: 5.0
  publish_frequency: 5.0
  rolling_window: true
  width: 80.0
  height: 80.0
  resolution: 0.05
  footprint_padding: 0.01
  plugins:
    - {name: static_layer, type: "costmap_2d::StaticLayer"}
    - {name: obstacles_layer, type: "costmap_2d::ObstacleLayer"}
    - {name: inflation_layer, type: "costmap_2d::InflationLayer"}
  obstacles_layer:
    observation_sources: scan
    footprint_clearing_enabled: true
    scan: {sensor_frame: front_laser, data_type: LaserScan, topic: front/scan, marking: true, clearing: true,
           inf_is_invalid: true, obstacle_range: 2.5, raytrace_range: 3.0}
  inflation_layer: {inflation_radius: 0.4, cost_scaling_factor: 10.0}

NavfnROS:
  allow_unknown: true
