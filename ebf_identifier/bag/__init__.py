"""MCAP bags in rosbag2 layout (mcap library, no rclpy)."""
