"""
rclpy nodes of the digital twin: thin adapters between parameters, messages and the physics.

``topics`` names every topic, type and QoS once; ``conversions`` is the only module that knows
message field layouts; ``params`` declares parameters with descriptors; the nodes are
``train_publisher``, ``bridge_simulator`` and ``compliance_monitor``; ``graph`` runs all three.
"""
