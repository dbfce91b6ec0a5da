"""aaco_planner: an A*-guided ant colony optimisation global planner for ROS 2."""

__version__ = '0.1.0'
