"""
The live graph's rules without ROS: admission of incoming data, passage completeness, readiness.

Nodes translate messages and parameters into these plain objects (integer-nanosecond stamps)
and act on their answers; the rules are tested here without spinning.
"""
