"""
The suite's topics as plain strings (docs/ARCHITECTURE.md), for code that must not import rclpy.

:mod:`ved_bridge_sim.nodes.topics` holds the same names with rclpy types and QoS; a test keeps
the two in step.
"""

from __future__ import annotations

from .qos import QosProfile

AXLE_EVENTS = '/train/axle_events'
PASSAGE = '/train/passage'
ACCELERATION = '/bridge/midspan/acceleration'
DISPLACEMENT = '/bridge/midspan/displacement'
PASSAGE_PEAKS = '/bridge/passage_peaks'
VERDICT = '/compliance/verdict'
DIAGNOSTICS = '/diagnostics'
CLOCK = '/clock'

TOPIC_TYPES: dict[str, str] = {
    AXLE_EVENTS: 'sensor_msgs/msg/JointState',
    PASSAGE: 'sensor_msgs/msg/JointState',
    ACCELERATION: 'sensor_msgs/msg/Imu',
    DISPLACEMENT: 'geometry_msgs/msg/PointStamped',
    PASSAGE_PEAKS: 'diagnostic_msgs/msg/DiagnosticArray',
    VERDICT: 'diagnostic_msgs/msg/DiagnosticArray',
    DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
    CLOCK: 'rosgraph_msgs/msg/Clock',
}
SUITE_TOPICS = tuple(TOPIC_TYPES)
PARAMETER_EVENTS = '/parameter_events'
# What the recorder records by default: the suite and the parameter changes of every node.
DEFAULT_RECORDED_TOPICS = SUITE_TOPICS + (PARAMETER_EVENTS,)

STREAM_QOS = QosProfile(depth=1000)
LATCHED_QOS = QosProfile(depth=1, durability='transient_local')
DIAGNOSTICS_QOS = QosProfile(depth=100)
CLOCK_QOS = QosProfile(depth=1, reliability='best_effort')
TOPIC_QOS: dict[str, QosProfile] = {
    AXLE_EVENTS: STREAM_QOS, PASSAGE: LATCHED_QOS, ACCELERATION: STREAM_QOS,
    DISPLACEMENT: STREAM_QOS, PASSAGE_PEAKS: LATCHED_QOS, VERDICT: LATCHED_QOS,
    DIAGNOSTICS: DIAGNOSTICS_QOS, CLOCK: CLOCK_QOS,
}

# Metadata record names written by the recorder.
PROVENANCE_RECORD = 'ved_bridge_sim.provenance'
NODE_PARAMETERS_RECORD = 'ved_bridge_sim.node_parameters'
RUN_END_RECORD = 'ved_bridge_sim.run_end'
