# A tuned profile for an AGV in a warehouse (e.g. the bundled Nav2 warehouse map,
# 1006 x 1674 cells at 0.03 m). Parameters not listed keep their defaults
# (config/aaco_planner.yaml lists them all).
#
# Types are strict: doubles need a decimal point (beta: 5.0, not 5).
# Use: ros2 run aaco_planner planner_node --ros-args --params-file config/warehouse.yaml
/aaco_planner:
  ros__parameters:
    algorithm: 'aaco'
    # A 0.6 m wide AGV: obstacles grow by its radius before planning.
    robot_radius: 0.3
    # The colony plans on 0.09 m cells (3 x 3 map cells, blocked when any is; the
    # factor must be odd) and the result is smoothed again at full resolution; at
    # 0.03 m a full-resolution plan across the warehouse takes many seconds.
    downsample_factor: 3
    # Ants search within 3 coarse cells (0.27 m) of the A* path: on this map the
    # colony then takes 0.05 s instead of 0.29 s, with the same path length.
    corridor_radius_cells: 3
    ant_count: 50
    max_iterations: 100
    stagnation_limit: 3
    # The paper's values for the colony.
    alpha: 1.0
    beta: 7.0
    rho: 0.9
    q: 1.0
    tau_base: 2.0
    tau_astar: 15.0
    elite_weight: 2.0
    pruning_k: 5
    heuristic: 'bidirectional_enhanced'
    smoothing: 'exact'
    # Goals dropped in RViz onto a rack edge snap to the nearest free cell within 0.5 m.
    goal_tolerance: 0.5
    start_escape: 0.5
    # Never block the robot for long: after 10 s the best path so far is returned.
    max_planning_time: 10.0
    # Poses every 0.1 m are plenty for a controller following the path.
    path_resolution: 0.1
    occupied_threshold: 65
    allow_unknown: false
