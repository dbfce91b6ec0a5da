"""
Serving plans: what a front end needs around the planner that is neither the algorithm nor ROS.

``scheduler`` queues requests for a pool of worker threads (bounded queue,
supersession, watchdog, shutdown, reply pacing); ``allocator`` tunes glibc's
allocator for a long-running planner process.  Nothing here imports rclpy or
a message package.
"""
