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
Reading every node's parameters through its parameter services, for the recorder's provenance.

Each node of the graph (except the recorder and hidden nodes) is asked once: its parameter
names (``list_parameters``), then their values (``get_parameters``), name by name when a batch
answer is incomplete; unanswered nodes are asked again after a while.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Iterator

from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python

PARAMETER_CLIENT_SETTLE_S = 0.3  # from creating a node's parameter clients to using them
PARAMETER_RETRY_S = 2.0  # ask a node again when its parameters are not all in by then


class ParameterHarvester:
    """
    The parameters of every other node of ``node``'s graph, each given once to ``on_parameters``.

    ``on_parameters(node_name, values)`` returns False when it could not take them (the node
    is then asked again). Call :meth:`poll` periodically (the recorder's discovery timer).

    """

    def __init__(self, node: Node, on_parameters: Callable[[str, dict[str, Any]], bool]) -> None:
        self._node = node
        self._on_parameters = on_parameters
        self._done: set[str] = set()
        self._queries: dict[str, dict[str, Any]] = {}

    @property
    def pending(self) -> bool:
        """Tell whether a node's parameters were asked for and are not all in."""
        return any(q['sent'] is not None for q in self._queries.values())

    def unfinished(self) -> Iterator[tuple[str, str, int]]:
        """(node, what happened, requests sent) of every node whose parameters are not in."""
        for node, query in self._queries.items():
            state = ('asked, no complete answer' if query['sent'] is not None
                     else 'its parameter services never became ready')
            yield node, state, query['generation']

    def poll(self) -> None:
        """
        Read the parameters of every node once (list, then each value), retrying when unanswered.

        The two service clients of a node are created on one discovery tick and used from a
        later one, once ready: a request sent before the client is matched would be lost.

        """
        me = self._node.get_fully_qualified_name()
        now = time.monotonic()
        for name, namespace in self._node.get_node_names_and_namespaces():
            full = (namespace.rstrip('/') + '/' + name) if namespace else '/' + name
            if full == me or name.startswith('_') or full in self._done:
                continue
            query = self._queries.get(full)
            if query is None:
                self._queries[full] = {
                    'list': self._node.create_client(ListParameters, f'{full}/list_parameters'),
                    'get': self._node.create_client(GetParameters, f'{full}/get_parameters'),
                    'created': now, 'sent': None, 'generation': 0}
                continue
            if now - query['created'] < PARAMETER_CLIENT_SETTLE_S or not (
                    query['list'].service_is_ready() and query['get'].service_is_ready()):
                continue
            if query['sent'] is not None and now - query['sent'] < PARAMETER_RETRY_S:
                continue
            query['sent'] = now
            query['generation'] += 1
            generation = query['generation']
            future = query['list'].call_async(ListParameters.Request())
            future.add_done_callback(
                lambda f, node=full, g=generation: self._on_parameter_names(node, g, f))

    def _on_parameter_names(self, node: str, generation: int, future: Any) -> None:
        query = self._queries.get(node)
        result = future.result()
        if query is None or generation != query['generation'] or result is None:
            return
        names = sorted(result.result.names)
        if not names:
            query['sent'] = None  # asked before the node declared its parameters: ask again
            return
        get_future = query['get'].call_async(GetParameters.Request(names=names))
        get_future.add_done_callback(
            lambda f: self._on_parameter_batch(node, generation, names, f))

    def _on_parameter_batch(self, node: str, generation: int, names: list[str],
                            future: Any) -> None:
        query = self._queries.get(node)
        result = future.result()
        if query is None or generation != query['generation'] or result is None:
            return
        if len(result.values) == len(names):
            self._store(node, {
                name: parameter_value_to_python(value)
                for name, value in zip(names, result.values)})
            return
        # a parameter declared without a value (an empty list default) makes the whole batch
        # answer with no values: ask name by name, one request at a time (a service keeps only
        # its last 10 requests)
        self._ask_next_parameter(node, generation, names, {})

    def _ask_next_parameter(self, node: str, generation: int, names: list[str],
                            values: dict[str, Any]) -> None:
        query = self._queries[node]
        name = names[len(values)]
        future = query['get'].call_async(GetParameters.Request(names=[name]))
        future.add_done_callback(
            lambda f: self._on_parameter_value(node, generation, names, values, name, f))

    def _on_parameter_value(self, node: str, generation: int, names: list[str],
                            values: dict[str, Any], name: str, future: Any) -> None:
        query = self._queries.get(node)
        if query is None or generation != query['generation']:
            return
        result = future.result()
        values[name] = (parameter_value_to_python(result.values[0])
                        if result is not None and result.values else None)
        if len(values) < len(names):
            self._ask_next_parameter(node, generation, names, values)
        else:
            self._store(node, values)

    def _store(self, node: str, values: dict[str, Any]) -> None:
        query = self._queries.pop(node)
        self._node.destroy_client(query['list'])
        self._node.destroy_client(query['get'])
        if self._on_parameters(node, values):
            self._done.add(node)
