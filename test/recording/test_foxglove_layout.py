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

"""The Foxglove layout refers to the suite's topics and the monitor's status keys."""

import json
from pathlib import Path
import re

from ved_bridge_sim.live import monitor
from ved_bridge_sim.nodes import compliance_monitor, topics
from ved_bridge_sim.recording import suite

LAYOUT = Path(__file__).resolve().parents[2] / 'config' / 'foxglove_layout.json'


def test_layout_panels_topics_and_limit_keys():
    layout = json.loads(LAYOUT.read_text())
    panels = layout['configById']
    kinds = {panel_id.split('!')[0] for panel_id in panels}
    assert {'Plot', 'DiagnosticSummary', 'DiagnosticStatusPanel', 'StateTransitions'} <= kinds

    def leaves(node):
        if isinstance(node, str):
            return [node]
        return leaves(node['first']) + leaves(node['second'])

    assert sorted(leaves(layout['layout'])) == sorted(panels)
    scripts = {s['name']: s['sourceCode'] for s in layout['userNodes'].values()}
    outputs = {}
    for name, source in scripts.items():
        inputs = json.loads(re.search(r'inputs = (\[.*?\]);', source).group(1))
        assert set(inputs) <= set(suite.SUITE_TOPICS)
        outputs[re.search(r'output = "(.*?)";', source).group(1)] = source
    for panel_id, config in panels.items():
        for path in config.get('paths', []):
            topic = path['value'].split('.')[0]
            assert topic in outputs or topic in suite.SUITE_TOPICS, path
            field = path['value'].split('.', 1)[1]
            if topic in outputs:
                assert field in outputs[topic]
    # the limit keys the scripts read are the ones the monitor publishes on /diagnostics
    source = Path(monitor.__file__).read_text()
    for key in ('Acceleration limit (m/s^2)', 'Displacement limit (m)'):
        assert f"'{key}'" in source
        assert any(f'"{key}"' in s for s in scripts.values())
    assert f'"{compliance_monitor.STATUS_NAME}"' in json.dumps(panels)


def test_suite_names_match_the_node_contract():
    assert {t.name: t.msg_type.__module__.split('.')[0] + '/msg/' + t.msg_type.__name__
            for t in topics.ALL_TOPICS} == suite.TOPIC_TYPES
    for topic in topics.ALL_TOPICS:
        ours = suite.TOPIC_QOS[topic.name]
        assert ours.depth == topic.qos.depth
        assert ours.latched == (topic.qos.durability.name == 'TRANSIENT_LOCAL')
        assert (ours.reliability == 'best_effort') == (
            topic.qos.reliability.name == 'BEST_EFFORT')
