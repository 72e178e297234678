"""ROS 2 bags: MCAP files as rosbag2 writes them (core, no rclpy: :mod:`mtmb_ros.bag.mcap_bag`)."""
