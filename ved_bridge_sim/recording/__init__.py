"""
MCAP writer, reader, recover, info and report, without ROS.

The recorder and player nodes are ``nodes/mcap_recorder.py`` and ``nodes/mcap_player.py``.
"""
