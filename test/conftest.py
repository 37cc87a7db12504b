"""Test isolation: every test run gets its own ROS domain, limited to this host."""

import os
import random

# always a fresh domain: an exported ROS_DOMAIN_ID would let two runs hear each other
os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 101))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('MPLBACKEND', 'Agg')
