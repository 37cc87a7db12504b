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
The contract between the nodes, the recorder, the player and the report (ROS-free).

This module holds the plain data every layer reads: topic names, message type names and QoS
(rmw's policy names), frames, diagnostic status names and value keys (units in the keys),
levels, and the one conversion between seconds and integer nanoseconds (standard library
only). Its submodules hold what crosses a boundary:

- :mod:`.records`: one frozen record per concept (axle event, passage description with the
  entry-instant rule, sample, passage peaks, verdict, status report);
- :mod:`.layouts`: the field layout of every message type, read and written in one place,
  duck typed, so rclpy messages and MCAP-decoded ones go through the same code;
- :mod:`.admission`: a record checked against ``physics.plausibility``, once, where it enters.

docs/ARCHITECTURE.md and docs/TOPICS.md describe the messages.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

NS_PER_S = 1_000_000_000


def s_to_ns(value_s: float) -> int:
    """Return the nearest integer ns of a time or duration in seconds."""
    return int(round(value_s * NS_PER_S))


def ns_to_s(value_ns: int) -> float:
    """Seconds (float) of a time or duration in integer ns."""
    return value_ns / NS_PER_S


# ------------------------------------------------------------------------------------- QoS

HISTORY = ('system_default', 'keep_last', 'keep_all', 'unknown')
RELIABILITY = ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available')
DURABILITY = ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available')
LIVELINESS = ('system_default', 'automatic', 'manual_by_node', 'manual_by_topic', 'unknown',
              'best_available')
# RMW_DURATION_INFINITE as rmw reports it for a publisher without a deadline or lifespan.
INFINITE_NS = 9223372036854775807


@dataclass(frozen=True)
class QosProfile:
    """A QoS profile with rmw's policy names (as rosbag2 stores them) and durations in ns."""

    history: str = 'keep_last'
    depth: int = 10
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = 'automatic'
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for name, allowed in (('history', HISTORY), ('reliability', RELIABILITY),
                              ('durability', DURABILITY), ('liveliness', LIVELINESS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f'{name} must be one of {allowed}, got {getattr(self, name)!r}')
        if self.depth < 0:
            raise ValueError(f'depth must be >= 0, got {self.depth!r}')

    @property
    def latched(self) -> bool:
        """Tell whether the durability is transient local (late subscribers get the latest)."""
        return self.durability == 'transient_local'

    def as_fields(self) -> dict[str, Any]:
        """Plain fields (for provenance)."""
        return asdict(self)


STREAM_DEPTH = 1000
DIAGNOSTICS_DEPTH = 100

# Streams and events are reliable (a lost sample or axle is an error, not noise);
# descriptions and verdicts are latched (transient local, depth 1) for late joiners.
EVENTS_QOS = QosProfile(depth=STREAM_DEPTH)
STREAM_QOS = EVENTS_QOS
# A consumer's subscription to a stream keeps a deeper history than the publisher offers: on
# a busy machine its callbacks fall behind, and the DDS reader holds what they have not taken
# yet (50 s of one stream at 200 Hz) rather than overwrite it. A result may come later, not
# lose samples. The MCAP recorder's queue_depth has the same default.
RECEIVE_DEPTH = 10_000
STREAM_RECEIVE_QOS = QosProfile(depth=RECEIVE_DEPTH)
LATCHED_QOS = QosProfile(depth=1, durability='transient_local')
DIAGNOSTICS_QOS = QosProfile(depth=DIAGNOSTICS_DEPTH)
# rclpy's TimeSource subscribes to /clock best effort with depth 1.
CLOCK_QOS = QosProfile(depth=1, reliability='best_effort')

# ---------------------------------------------------------------------------------- topics


@dataclass(frozen=True)
class Topic:
    """A topic of the contract: default name, message type (``pkg/msg/Type``) and QoS."""

    name: str
    type_name: str
    qos: QosProfile


AXLE_EVENTS = Topic('/train/axle_events', 'sensor_msgs/msg/JointState', EVENTS_QOS)
PASSAGE = Topic('/train/passage', 'sensor_msgs/msg/JointState', LATCHED_QOS)
ACCELERATION = Topic('/bridge/midspan/acceleration', 'sensor_msgs/msg/Imu', STREAM_QOS)
DISPLACEMENT = Topic('/bridge/midspan/displacement', 'geometry_msgs/msg/PointStamped',
                     STREAM_QOS)
PASSAGE_PEAKS = Topic('/bridge/passage_peaks', 'diagnostic_msgs/msg/DiagnosticArray',
                      LATCHED_QOS)
VERDICT = Topic('/compliance/verdict', 'diagnostic_msgs/msg/DiagnosticArray', LATCHED_QOS)
DIAGNOSTICS = Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', DIAGNOSTICS_QOS)
CLOCK = Topic('/clock', 'rosgraph_msgs/msg/Clock', CLOCK_QOS)

# The digital twin (docs/TWIN.md): measured streams in, its prediction and results out; its
# damper health goes on DIAGNOSTICS. The measured acceleration has its own default name so a
# recording never mixes it with the simulator's stream.
MEASURED_ACCELERATION = Topic('/twin/measured/acceleration', 'sensor_msgs/msg/Imu', STREAM_QOS)
WHEEL_DETECTORS = Topic('/twin/wheel_detectors', 'sensor_msgs/msg/TimeReference', STREAM_QOS)
PREDICTED_ACCELERATION = Topic('/twin/predicted/acceleration', 'sensor_msgs/msg/Imu',
                               STREAM_QOS)
TWIN_PASSAGE = Topic('/twin/passage', 'diagnostic_msgs/msg/DiagnosticArray', LATCHED_QOS)
# The optional measured mid-span displacement: not in the suite, so not recorded by default
# (name it in the recorder's topics to record it).
MEASURED_DISPLACEMENT = Topic('/twin/displacement', 'geometry_msgs/msg/PointStamped',
                              STREAM_QOS)
TWIN_TOPICS = (MEASURED_ACCELERATION, WHEEL_DETECTORS, PREDICTED_ACCELERATION, TWIN_PASSAGE)

ALL_TOPICS = (AXLE_EVENTS, PASSAGE, ACCELERATION, DISPLACEMENT, PASSAGE_PEAKS, VERDICT,
              DIAGNOSTICS, CLOCK) + TWIN_TOPICS
# A viaduct of N spans (physics/viaduct.py): span 1 keeps the names above (a one-span deck is
# unchanged, every reader of the suite sees span 1); span k >= 2 has its streams and exact
# peaks under a namespace of its own, /bridge/span_<k>/... . With N > 1 the monitor judges
# each span on /compliance/span_<k>/verdict (span 1 too) and the whole passage on VERDICT.
SPAN_NAMESPACE = 'span_'
SPAN_TOPICS = (ACCELERATION, DISPLACEMENT, PASSAGE_PEAKS)


def span_topic_name(name: str, index: int, keep_first: bool = True) -> str:
    """
    Return the topic ``name`` of span ``index`` (from 1) of a viaduct.

    ``/bridge/midspan/acceleration`` of span 3 is ``/bridge/span_3/midspan/acceleration``:
    the namespace goes after the first name component (or first, for a one-component name).
    Span 1 keeps the name itself unless ``keep_first`` is false (a viaduct's span verdicts).

    """
    if isinstance(index, bool) or not isinstance(index, int) or index < 1:
        raise ValueError(f'span index must be an integer >= 1, got {index!r}')
    if index == 1 and keep_first:
        return name
    parts = name.strip('/').split('/', 1)
    if len(parts) == 1:
        return f'/{SPAN_NAMESPACE}{index}/{parts[0]}'
    return f'/{parts[0]}/{SPAN_NAMESPACE}{index}/{parts[1]}'


def span_topic(topic: Topic, index: int, keep_first: bool = True) -> Topic:
    """Return ``topic`` of span ``index`` (:func:`span_topic_name`), same type and QoS."""
    return Topic(span_topic_name(topic.name, index, keep_first), topic.type_name, topic.qos)


def span_frame(index: int) -> str:
    """Return the mid-span frame of span ``index``: ``deck_midspan``, ``span_<k>/deck_midspan``."""
    return MIDSPAN_FRAME if index == 1 else f'{SPAN_NAMESPACE}{index}/{MIDSPAN_FRAME}'


def viaduct_topics(n_spans: int) -> tuple[Topic, ...]:
    """Return the topics a viaduct of ``n_spans`` adds to the suite (none for one span)."""
    if n_spans <= 1:
        return ()
    return tuple(span_topic(t, k) for k in range(2, n_spans + 1) for t in SPAN_TOPICS) + tuple(
        span_topic(VERDICT, k, keep_first=False) for k in range(1, n_spans + 1))


# A viaduct's own topics up to this many spans, recorded by default (subscribed when their
# publisher appears, so a one-span run records nothing more)
RECORDED_SPANS = 8
VIADUCT_TOPICS = viaduct_topics(RECORDED_SPANS)

# Published by every node (rclpy), recorded with the suite; not part of the suite.
PARAMETER_EVENTS = '/parameter_events'
PARAMETER_EVENT_TYPE = 'rcl_interfaces/msg/ParameterEvent'

# ---------------------------------------------------------------------------------- frames

ENTRANCE_FRAME = 'bridge_entrance'
MIDSPAN_FRAME = 'deck_midspan'
ACCELEROMETER_FRAME = 'accelerometer_midspan'  # the measured (and predicted) acceleration
DISPLACEMENT_SENSOR_FRAME = 'displacement_midspan'  # the measured displacement

# ------------------------------------------------------------------------------ axle names

AXLE_SEPARATOR = '/axle_'


def axle_name(train: str, index: int) -> str:
    """``<train>/axle_<k>``, k from 1 (the JointState names of the axle topics)."""
    return f'{train}{AXLE_SEPARATOR}{index}'


def split_axle_name(name: str) -> tuple[str, int]:
    """(train, k) of ``<train>/axle_<k>``; ValueError when the name has another form."""
    train, sep, index = name.rpartition(AXLE_SEPARATOR)
    if not sep or not train or not index.isdigit() or int(index) < 1:
        raise ValueError(f'axle name {name!r} is not of the form <train>/axle_<k>')
    return train, int(index)


# ----------------------------------------------------------------------------- diagnostics

LEVEL_NAMES = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}  # DiagnosticStatus levels

SIMULATOR_NODE = 'bridge_simulator'
MONITOR_NODE = 'compliance_monitor'
RECORDER_NODE = 'mcap_recorder'
# The recorder subscribes to this topic (std_msgs/msg/Empty, nothing is ever published on it)
# once its subscriptions to the simulator's streams have matched the simulator's publishers:
# "matched", not "subscribed", is what makes a passage's first samples reach the recording,
# and a subscription is what the train publisher's readiness can see of another node.
RECORDER_MATCHED_TOPIC = '/mcap_recorder/streams_matched'
# Status names start with the node's name: '<node>: <what>'.
SIMULATOR_STATUS_NAME = f'{SIMULATOR_NODE}: engine'
MONITOR_STATUS_NAME = f'{MONITOR_NODE}: deck compliance'
PEAKS_STATUS_NAME = f'{SIMULATOR_NODE}: passage peaks'
VERDICT_STATUS_NAME = f'{MONITOR_NODE}: passage verdict'

TRAIN_KEY = 'Train'
SPEED_KEY = 'Speed (km/h)'
PEAK_ACCELERATION_KEY = 'Peak acceleration (m/s^2)'
PEAK_DISPLACEMENT_KEY = 'Peak displacement (m)'
ACCELERATION_LIMIT_KEY = 'Acceleration limit (m/s^2)'
DISPLACEMENT_LIMIT_KEY = 'Displacement limit (m)'
VERDICT_KEY = 'Verdict'

# /bridge/passage_peaks: these keys in this order, then the completeness keys.
PEAK_KEYS = (TRAIN_KEY, SPEED_KEY, PEAK_ACCELERATION_KEY,
             'Time of peak acceleration (s)', 'Displacement at peak acceleration (m)',
             PEAK_DISPLACEMENT_KEY, 'Time of peak displacement (s)',
             'Acceleration at peak displacement (m/s^2)')
# /compliance/verdict: these keys in this order, then PEAK_SOURCE_KEY and completeness.
VERDICT_KEYS = (TRAIN_KEY, SPEED_KEY, PEAK_ACCELERATION_KEY,
                'Time of peak acceleration (s)', PEAK_DISPLACEMENT_KEY,
                ACCELERATION_LIMIT_KEY, DISPLACEMENT_LIMIT_KEY,
                'Acceleration margin (m/s^2)', 'Displacement margin (m)', VERDICT_KEY)
PEAK_SOURCE_KEY = 'Peak source'
# completeness of a passage (peaks and verdict); absent in recordings made before them
AXLES_SEEN_KEY = 'Axles seen'
AXLES_EXPECTED_KEY = 'Axles expected'
COMPLETE_KEY = 'Complete'
INCOMPLETE_REASON_KEY = 'Incomplete reason'
REJECTED_SAMPLES_KEY = 'Rejected samples'

VERDICT_OUTCOMES = ('pass', 'fail', 'incomplete')  # values of VERDICT_KEY
PEAK_SOURCES = ('exact', 'stream', 'stream (low-passed)')  # values of PEAK_SOURCE_KEY

# The simulator's engine status (SIMULATOR_STATUS_NAME) counters that the report reads.
SAMPLES_PUBLISHED_KEY = 'Samples published'
SIMULATOR_EVENT_KEYS = ('Axle events accepted', 'Late axles', 'Largest lateness (s)',
                        'Rejected events', 'Duplicate events')

# The monitor's status (MONITOR_STATUS_NAME): refused samples by rule.
MONITOR_RULE_KEYS = {'non-finite': 'Non-finite samples',
                     'stamp not positive': 'Samples stamped <= 0',
                     'out of order': 'Out-of-order samples (duplicate or backward)',
                     'future': 'Samples stamped ahead of the clock'}

# The twin's statuses: one on TWIN_PASSAGE per passage, the damper health on DIAGNOSTICS.
TWIN_NODE = 'twin'
TWIN_PASSAGE_STATUS_NAME = f'{TWIN_NODE}: passage'
TWIN_HEALTH_STATUS_NAME = f'{TWIN_NODE}: damper health'
# /twin/passage values (numbers as text, 10 significant digits; 'nan' when not identified)
TWIN_PASSAGE_KEY = 'Passage'
TWIN_TRAIN_STATUS_KEY = 'Train status'
FIRST_FREQUENCY_KEY = 'First frequency (Hz)'
FIRST_FREQUENCY_SIGMA_KEY = 'First frequency sigma (Hz)'
DAMPING_RATIO_KEY = 'Total damping ratio (-)'
DAMPING_RATIO_SIGMA_KEY = 'Total damping ratio sigma (-)'
FIT_STATUS_KEY = 'Fit status'
RESIDUAL_RMS_KEY = 'Residual RMS (m/s^2)'
MEASURED_PEAK_KEY = 'Measured peak (m/s^2)'
PREDICTED_PEAK_KEY = 'Predicted peak (m/s^2)'
PEAK_RATIO_KEY = 'Peak ratio (-)'
TIMING_OFFSET_KEY = 'Timing offset (s)'
REASONS_KEY = 'Reasons'
PREDICTED_SAMPLES_KEY = 'Predicted samples'
# damper health values (the tracked estimates use the frequency and damping keys above)
DESIGN_FREQUENCY_KEY = 'Design first frequency (Hz)'
DESIGN_DAMPING_RATIO_KEY = 'Design total damping ratio (-)'
ADDED_DAMPING_LOSS_KEY = 'Added damping loss (-)'
REJECTED_ESTIMATES_KEY = 'Rejected estimates'
PREDICTED_COMPLIANCE_KEY = 'Predicted compliance'
PASSAGES_PROCESSED_KEY = 'Passages processed'
SAMPLES_RECEIVED_KEY = 'Samples received'
PULSES_RECEIVED_KEY = 'Pulses received'
SAMPLES_REJECTED_KEY = 'Samples rejected'
FAILED_JOBS_KEY = 'Failed passages'
LONGEST_CALLBACK_KEY = 'Longest callback (s)'
LONGEST_CALLBACK_CPU_KEY = 'Longest callback CPU time (s)'
LARGEST_SAMPLE_LAG_KEY = 'Largest sample lag (s)'
# the sensor emulator's status on DIAGNOSTICS (SAMPLES_PUBLISHED_KEY and these)
EMULATOR_NODE = 'sensor_emulator'
EMULATOR_STATUS_NAME = f'{EMULATOR_NODE}: campaign'
PULSES_PUBLISHED_KEY = 'Pulses published'
MESSAGES_TOTAL_KEY = 'Messages in the campaign'
# the run configuration (provenance) of an emulated campaign: its truth per passage
TRUTH_CONFIG_KEY = 'truth'
