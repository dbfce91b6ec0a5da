# A tuned profile for a 0.6 m AGV in a warehouse (e.g. the bundled Nav2 warehouse map,
# 1006 x 1674 cells at 0.03 m), planned at full resolution. Parameters not listed keep their
# defaults (config/aaco_planner.yaml lists them all).
#
# Types are strict: doubles need a decimal point (beta: 5.0, not 5).
# Use: ros2 run aaco_planner planner_node --ros-args --params-file config/warehouse.yaml
/aaco_planner:
  ros__parameters:
    algorithm: 'aaco'
    # A 0.6 m wide AGV: obstacles grow by its radius before planning.
    robot_radius: 0.3
    # Full resolution: the compiled engine plans across this map in a few hundred ms
    # (benchmarks/results/engine.md), so no downsample_factor or corridor is needed.
    downsample_factor: 1
    corridor_radius_cells: 0
    # Keep off racks where the aisle allows it: Nav2's inflation-layer gradient up to
    # 0.55 m from an obstacle, and the cost and turning in the objective
    # (benchmarks/results/costaware.md: mean cost along the path 0-5 % of the length-only
    # path's, about 2 % longer, about 1.25x the planning time).
    inflation_radius: 0.55
    cost_scaling_factor: 3.0
    cost_weight: 3.0
    turn_weight: 1.0
    # The measured defaults for the colony (the paper's alpha, beta, rho, Q; 20 ants).
    heuristic: 'detour'
    astar_connectivity: 16
    shortcut: 'optimal'
    smoothing: 'exact'
    # Goals dropped in RViz onto a rack edge snap to the nearest free cell within 0.5 m.
    goal_tolerance: 0.5
    start_escape: 0.5
    # Never block the robot for long: the whole plan is bounded; when the colony runs out
    # of time the best path so far is returned.
    max_planning_time: 2.0
    # Replans to the same goal (Nav2 replans once a second) reuse the goal's field.
    replan_cache_mb: 200.0
    # Poses every 0.1 m are plenty for a controller following the path.
    path_resolution: 0.1
    occupied_threshold: 65
    allow_unknown: false
