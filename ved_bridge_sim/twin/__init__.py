"""The digital twin on measured data (ROS-free): detectors, identification, health."""
