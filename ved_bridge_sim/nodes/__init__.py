"""
The rclpy nodes: thin adapters between parameters, messages and the ROS-free layers.

Every module that imports rclpy or a message package lives here. ``params`` declares
parameters with descriptors and starts every node the same way (``run_node``); ``topics``
gives the contract's topics their rclpy types and QoS; ``conversions`` makes rclpy messages
for the contract's layouts. The nodes: ``train_publisher``, ``bridge_simulator``,
``compliance_monitor``, ``foxglove_server``, ``twin``, ``sensor_emulator`` and the MCAP
recorder and player; ``graph`` and ``twin_graph`` start them as processes (``probe``
observes a graph in tests and benchmarks).
"""
