"""ved_bridge_sim: railway bridges retrofitted with viscoelastic dampers (physics, ROS 2, MCAP)."""

__version__ = '0.1.0'
