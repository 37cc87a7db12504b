"""MCAP recording, replay, recover and report (the writer layer needs no rclpy)."""
