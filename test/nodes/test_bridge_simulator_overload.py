# Copyright 2026 ved_bridge_sim developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Implausible axle events are refused with a counted reason; the next passage is exact again.

Work per callback is bounded (floods are shed and counted, memory bounded). In-process nodes on
one executor; exactness against the offline solver as in test_exactness.
"""

import time

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from ved_bridge_sim.contract.records import AxleEvent, PassageDescription
from ved_bridge_sim.nodes import conversions as conv
from ved_bridge_sim.nodes import topics
from ved_bridge_sim.nodes.bridge_simulator import BridgeSimulator, STATUS_NAME
from ved_bridge_sim.nodes.probe import GraphProbe, spin_until
from ved_bridge_sim.physics.scenario import paper_scenario
from ved_bridge_sim.physics.solver import passage_peaks
from ved_bridge_sim.physics.trains import Train

pytestmark = pytest.mark.ros

SHORT = Train('short_train', [0.0, 2.5, 15.0, 17.5, 24.0], [170e3, 170e3, 190e3, 190e3, 120e3])
SPEED = 55.0


class Bench:
    """A simulator on bridge 2 with VEDs, a probe and a tester, in the test's context."""

    def __init__(self, context, **params):
        self.context = context
        self.executor = SingleThreadedExecutor(context=context)
        params = {'scenario_file': 'bridge_2_veds.yaml', 'passage_gap_s': 0.5, **params}
        self.simulator = BridgeSimulator(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        self.probe = GraphProbe(context=context)
        self.tester = rclpy.create_node('tester', context=context)
        self.nodes = [self.simulator, self.probe, self.tester]
        for node in self.nodes:
            self.executor.add_node(node)
        self.events = self.tester.create_publisher(
            topics.AXLE_EVENTS.msg_type, topics.AXLE_EVENTS.name, topics.EVENTS_QOS)
        self.passages = self.tester.create_publisher(
            topics.PASSAGE.msg_type, topics.PASSAGE.name, topics.PASSAGE.qos)
        assert self.spin_until(lambda: self.events.get_subscription_count() >= 2
                               and self.passages.get_subscription_count() >= 2
                               and self.probe.acceleration)

    def spin_until(self, condition, timeout_s=30.0):
        return spin_until(self.executor, condition, timeout_s)

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def now_ns(self):
        return self.simulator.get_clock().now().nanoseconds

    def send(self, train, index, stamp_ns, load_n, speed):
        self.events.publish(conv.axle_event_msg(
            AxleEvent(train, index, stamp_ns, load_n, speed)))

    def valid_passage(self):
        """Describe a passage of SHORT starting 0.3 s ahead; return its description."""
        description = PassageDescription(SHORT, self.now_ns() + 300_000_000, SPEED)
        self.passages.publish(conv.passage_msg(description))
        for event in description.axle_events():
            self.events.publish(conv.axle_event_msg(event))
        return description

    def check_exact(self, description):
        """Check the peaks of that passage: complete and equal to the offline solver's."""
        assert self.spin_until(lambda: any(
            p.first_entry_ns == description.first_entry_ns for p in self.probe.peaks))
        (report,) = [p for p in self.probe.peaks
                     if p.first_entry_ns == description.first_entry_ns]
        assert report.complete and report.axles_seen == 5, report.incomplete_reason
        events = description.axle_events()
        offsets = [(e.stamp_ns - events[0].stamp_ns) / 1e9 * SPEED for e in events]
        system = paper_scenario('paper_bridge_2', True, 'paper').modal_system()
        exact = passage_peaks(system, Train('ref', offsets, SHORT.axle_loads_n), SPEED)
        assert report.peaks.peak_acceleration_m_per_s2 == pytest.approx(
            exact.peak_acceleration_m_per_s2, rel=1e-9)
        assert report.peaks.peak_displacement_m == pytest.approx(exact.peak_displacement_m,
                                                                 rel=1e-9)

    def deck_at_rest(self, after_ns, below_m_per_s2=1e-10, samples=40):
        """Tell whether the last samples, stamped after ``after_ns``, are below a bound."""
        tail = self.probe.acceleration[-samples:]
        return len(tail) == samples and tail[0][0] > after_ns and all(
            abs(a) < below_m_per_s2 for _, a, _ in tail)

    def close(self):
        for node in self.nodes:
            node.destroy_node()
        self.executor.shutdown()


@pytest.fixture
def bench(context):
    b = Bench(context)
    yield b
    b.close()


def test_implausible_speed_and_load_are_rejected_and_the_next_passage_is_exact(bench):
    # without bounds one axle at 1e8 m/s froze the simulator for 79 s (2 GB), 1e9 m/s killed it
    # (MemoryError); a 1e12 N axle was accepted and the next passage read 346,663 m/s^2
    now = bench.now_ns()
    bench.send('X', 1, now + 100_000_000, 170e3, 1e8)
    bench.send('X', 1, now + 110_000_000, 170e3, 1e9)
    bench.send('Y', 1, now + 120_000_000, 1e12, SPEED)
    assert bench.spin_until(lambda: bench.simulator.sim.rejected_events >= 3)
    assert bench.simulator.sim.rejections == {'speed_m_per_s': 2, 'load_n': 1}
    assert bench.simulator.sim.events_accepted == 0
    description = bench.valid_passage()
    bench.check_exact(description)
    assert bench.spin_until(lambda: 'speed_m_per_s 2' in (
        bench.probe.status_values(STATUS_NAME) or {}).get('Rejected events by rule', ''))
    assert bench.probe.status_values(STATUS_NAME)['Rejected events by rule'] == (
        'load_n 1, speed_m_per_s 2')


def test_a_20000_axle_message_is_refused_before_parsing(bench):
    # without a size check one JointState with 20,000 axles stalled the simulator for about 20 s
    msg = JointState()
    msg.header.stamp = conv.time_msg(bench.now_ns())
    msg.name = ['not an axle name'] * 20_000       # never parsed: refused by its size
    msg.velocity = [SPEED] * 20_000
    msg.effort = [1e5] * 20_000
    bench.events.publish(msg)
    assert bench.spin_until(lambda: bench.simulator.sim.rejected_events >= 1)
    assert bench.simulator.sim.rejections == {'axle count': 1}
    bench.check_exact(bench.valid_passage())


@pytest.mark.slow
def test_a_flood_of_single_axle_passages_is_shed_bounded_and_recovers(bench):
    # without shedding, single-axle passages at about 2,000/s stalled the simulator for good
    # (6.9 GB RSS, no recovery 200 s later; a valid passage afterwards got nothing)
    simulator = bench.simulator
    bound = simulator.get_parameter('max_open_passages').value
    start = bench.now_ns() + 200_000_000
    largest_open = 0
    for k in range(3000):                       # 3,000 passages 0.5 ms apart, light axles
        bench.send(f'flood_{k % 7}', 1, start + k * 500_000, 1e3, SPEED)
        if k % 50 == 0:
            bench.executor.spin_once(timeout_sec=0.0)
            largest_open = max(largest_open, len(simulator.sim.tracker.open))
    assert bench.spin_until(lambda: simulator.sim.shed_events > 0)
    assert largest_open <= bound and len(simulator.sim.tracker.open) <= bound
    assert simulator.sim.events_accepted <= 3 * bound
    # the flood's passages close by the gap rule, each flagged partial, and shedding stops
    assert bench.spin_until(lambda: not simulator.sim.tracker.open)
    assert simulator.sim.partial_passages == simulator.sim.passages_published > 0
    assert all('no passage description' in p.incomplete_reason for p in bench.probe.peaks)
    shed = simulator.sim.shed_events
    assert bench.spin_until(lambda: bench.deck_at_rest(start + 3000 * 500_000), 60.0)
    description = bench.valid_passage()
    bench.check_exact(description)
    assert simulator.sim.shed_events == shed
    # the status is periodic: the next one counts every shed event, and no more
    assert bench.spin_until(
        lambda: int(bench.probe.status_values(STATUS_NAME)['Shed events']) == shed, 10.0)


@pytest.mark.slow
def test_a_flood_of_distinct_speeds_keeps_the_engine_work_and_memory_bounded(bench):
    # every distinct speed on the deck is a group the engine sums at every sample: 512 of
    # them made each sample cost about 8 ms (the stream fell seconds behind)
    from ved_bridge_sim.live.simulator import MAX_DECK_SPEEDS
    from ved_bridge_sim.physics.streaming import SPEED_MEMORY
    simulator = bench.simulator
    start = bench.now_ns() + 200_000_000
    speeds = np.linspace(40.0, 80.0, 2 * SPEED_MEMORY)
    for k, speed in enumerate(speeds):          # one passage of many axles, each its speed
        bench.send('mixed', k + 1, start + k * 500_000, 1e3, float(speed))
    assert bench.spin_until(
        lambda: simulator.sim.events_accepted + simulator.sim.shed_events == speeds.size)
    assert simulator.sim.shed_events >= speeds.size - MAX_DECK_SPEEDS
    assert len(simulator.sim.engine.speeds_on_deck) <= MAX_DECK_SPEEDS
    assert bench.spin_until(lambda: not simulator.sim.tracker.open and bench.probe.peaks)
    assert 'shed under overload' in bench.probe.peaks[-1].incomplete_reason
    assert bench.spin_until(lambda: bench.deck_at_rest(start + speeds.size * 500_000), 60.0)
    bench.check_exact(bench.valid_passage())
    assert simulator.sim.engine.cached_speeds <= SPEED_MEMORY
