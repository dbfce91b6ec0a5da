"""
The ROS 2 layer: the only part of aaco_planner that imports rclpy and messages.

``parameters`` holds the parameter table, ``conversions`` turns messages into
core objects and back, ``planner_node`` is the node; ``map_publisher`` and
``send_goal`` are launch-free helper scripts.
"""
