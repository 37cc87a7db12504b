"""
The live graph's rules without ROS: the simulator, the monitor, passages, readiness, Foxglove.

Nodes turn messages into the contract's records (integer-nanosecond stamps) and parameters
into settings; these classes admit the records (``contract.admission``), act on them and
return records to publish; they are tested here without spinning.
"""
