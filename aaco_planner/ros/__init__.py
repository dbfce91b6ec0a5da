"""
The ROS 2 layer: the only part of aaco_planner that imports rclpy and messages.

``parameters`` holds the parameter table, ``conversions`` turns messages into
core objects and back, ``node`` is the node (an adapter: it converts, calls
and publishes; ``planner_node`` is the program that starts it), with
``interface`` (its topics and codes), ``requests`` (a map made ready, a
request planned), ``parameter_sets``, ``diagnostics``
and ``run`` (signals and the spin loop); the queue and its workers are
:mod:`aaco_planner.server`.  ``map_publisher`` and ``send_goal`` are
launch-free helper scripts.
"""
