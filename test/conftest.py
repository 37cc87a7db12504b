"""
Test isolation: a random ROS domain for the run, a different one for every test, limited to this
host, so that a node still shutting down from one test is never heard by the next, and two
runs never hear each other.
"""

import itertools
import os
import random

import pytest

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('MPLBACKEND', 'Agg')
_FIRST_DOMAIN = random.SystemRandom().randint(1, 101)
_NEXT = itertools.count()
os.environ['ROS_DOMAIN_ID'] = str(_FIRST_DOMAIN)


@pytest.fixture(autouse=True)
def own_ros_domain(monkeypatch):
    """ROS_DOMAIN_ID for this test (inherited by the processes it starts), 1..101."""
    domain = (_FIRST_DOMAIN + next(_NEXT)) % 101 + 1
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    return domain


@pytest.fixture
def context(own_ros_domain):
    """A private rclpy context on this test's domain, shut down after it."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)
