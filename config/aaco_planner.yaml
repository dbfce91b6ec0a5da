# Every parameter of the aaco_planner node with its default value.
# Generated from aaco_planner/ros/parameters.py (the one parameter table);
# test/test_parameters.py keeps the two equal.
#
# Types are strict: doubles need a decimal point (beta: 5.0, not 5).
# Use: ros2 run aaco_planner planner_node --ros-args --params-file config/aaco_planner.yaml
/aaco_planner:
  ros__parameters:
    # aaco (A*-guided ACO), aco (traditional ACO) or astar (A* + smoothing only) (one of: aaco,
    # aco, astar)
    algorithm: 'aaco'
    # pheromone exponent alpha (range [0, 10])
    alpha: 1.0
    # heuristic exponent beta (range [0, 20])
    beta: 7.0
    # pheromone evaporation rate rho (range [0, 1])
    rho: 0.9
    # pheromone deposit constant Q (range (0, 1e+06])
    q: 1.0
    # ants per iteration M (range [1, 1000])
    ant_count: 50
    # iteration limit (range [1, 10000])
    max_iterations: 100
    # improvement 1: seed pheromone on the A* path (tau_astar) over tau_base
    astar_init: true
    # initial pheromone tau_0 on every edge (range (0, 1e+06])
    tau_base: 2.0
    # initial pheromone on A* path edges (tau_0 + dtau_A) (range (0, 1e+06])
    tau_astar: 15.0
    # improvement 2: goal = 1/d(j,E), bidirectional = 1/(d(S,j)+d(j,E)), bidirectional_enhanced
    # = 1/(w_start d(S,j) + w_goal d(j,E) + epsilon)^gamma (one of: goal, bidirectional,
    # bidirectional_enhanced)
    heuristic: 'bidirectional_enhanced'
    # enhanced heuristic weight w1 on d(S,j) (range [0, 100])
    w_start: 0.3
    # enhanced heuristic weight w2 on d(j,E) (range [0, 100])
    w_goal: 1.0
    # enhanced heuristic offset epsilon [cells] (range [0, 1e+06])
    heuristic_epsilon: 1.0
    # enhanced heuristic exponent gamma (range (0, 10])
    gamma: 1.0
    # improvement 4: elite deposit e*Q/L_best on the best path; 0 is off (range [0, 1000])
    elite_weight: 2.0
    # improvement 5: keep the K allowed neighbours nearest the goal; 8 is off (range [1, 8])
    pruning_k: 5
    # stop after this many iterations without a shorter best path; 0 is off (range [0, 10000])
    stagnation_limit: 10
    # improvement 3: line-of-sight shortcutting with the exact (every touched cell) or the
    # paper's sampled test, or none (one of: exact, sampled, none)
    smoothing: 'exact'
    # sample spacing delta of the sampled line-of-sight test [cells] (range (0, 10])
    los_sample_step: 0.5
    # a blocked goal moves to the nearest free cell within this distance [m] (range [0, 1000])
    goal_tolerance: 0.5
    # a blocked start (e.g. inside inflation) escapes to the nearest free cell within this
    # distance [m] (range [0, 1000])
    start_escape: 0.5
    # planning time budget [s]; when it runs out the best path so far is returned; 0 is no
    # budget (range [0, 3600])
    max_planning_time: 0.0
    # random seed; -1 draws a fresh one per plan (range [-1, 2147483647])
    seed: -1
    # plan the colony on a grid coarser by this factor (a coarse cell is blocked when any of its
    # cells is); 1 is off (range [1, 16])
    downsample_factor: 1
    # restrict the colony to cells within this distance of the A* path [planning cells]; 0 is
    # the whole map (range [0, 100000])
    corridor_radius_cells: 0
    # obstacles are inflated by this radius before planning (a cell is blocked when its centre
    # lies within the radius of an obstacle cell centre) [m] (range [0, 10])
    robot_radius: 0.3
    # OccupancyGrid values >= this are obstacles (0..100 scale) (range [1, 100])
    occupied_threshold: 65
    # plan through unknown (-1) cells; when false they are obstacles
    allow_unknown: false
    # spacing of the poses of the published Path [m]; 0 is the map resolution (range [0, 100])
    path_resolution: 0.0
    # publish the pheromone of the last plan on pheromone_topic (0..100)
    publish_pheromone: false
    # larger maps (width x height) are refused before any allocation [cells] (range [1,
    # 2147483647]; read-only (set at start-up))
    max_map_cells: 64000000
    # subscribe to the map with transient-local durability (map_server); false for a volatile
    # map publisher (read-only (set at start-up))
    map_subscribe_transient_local: true
    # nav_msgs/OccupancyGrid input (not empty; read-only (set at start-up))
    map_topic: 'map'
    # geometry_msgs/PoseWithCovarianceStamped start pose (RViz 2D Pose Estimate) (not empty;
    # read-only (set at start-up))
    initial_pose_topic: 'initialpose'
    # an extra PoseWithCovarianceStamped start-pose topic (e.g. amcl_pose); empty is none
    # (read-only (set at start-up))
    pose_topic: ''
    # geometry_msgs/PoseStamped goal (RViz 2D Goal Pose); plans from the latest start pose (not
    # empty; read-only (set at start-up))
    goal_topic: 'goal_pose'
    # nav_msgs/Path output (transient local, depth 1) (not empty; read-only (set at start-up))
    plan_topic: 'plan'
    # nav_msgs/OccupancyGrid of the inflated map (transient local), for RViz (not empty;
    # read-only (set at start-up))
    inflated_map_topic: 'inflated_map'
    # nav_msgs/OccupancyGrid of the last plan's pheromone (transient local) (not empty;
    # read-only (set at start-up))
    pheromone_topic: 'pheromone_map'
    # nav_msgs/srv/GetPlan service (not empty; read-only (set at start-up))
    make_plan_service: 'make_plan'
