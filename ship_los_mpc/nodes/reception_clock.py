# Copyright 2026 ship_los_mpc maintainers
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
The node clock at a message's reception by the middleware, as rosbag2 logs it.

Shared by ``mcap_recorder`` (log time of each recorded message) and ``foxglove_server`` (log
time of each forwarded message). A serialized subscription's message info carries the
reception time on the system clock. Without sim time that is the answer; in a sim-time graph
it is the value of the latest ``/clock`` received at or before it, from a
:class:`~ship_los_mpc.recording.clock_history.ClockHistory` fed by a deep best-effort
``/clock`` subscription of its own, drained first whenever a message is newer than the latest
sample (a backlogged executor runs callbacks late, when ``/clock`` has moved on).
"""

from __future__ import annotations

from typing import Callable, Optional

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

from ship_los_mpc.contract import CLOCK
from ship_los_mpc.recording.clock_history import clock_ns_from_cdr, ClockHistory, \
    DEFAULT_CAPACITY

#: Queue depth of the /clock subscription: every sample must survive until the next
#: message drains the queue, also while backlogged.
CLOCK_QUEUE_DEPTH = 1000

#: Called with (serialized /clock, message info, its value in ns) for each usable sample.
ClockCallback = Callable[[bytes, dict, int], None]


class ReceptionClock:
    """
    Map a message's reception to the node clock then (sim time or system time), ns.

    Parameters
    ----------
    node : rclpy.node.Node
        The node; its ``/clock`` subscription is made here (always, since
        ``use_sim_time`` may be switched on at run time), and an accepted change of
        ``use_sim_time`` is followed.
    capacity : int
        Samples the clock history keeps at least.
    on_clock : callable, optional
        Called for each usable ``/clock`` sample (after it is in the history).

    """

    def __init__(self, node: Node, capacity: int = DEFAULT_CAPACITY,
                 on_clock: Optional[ClockCallback] = None) -> None:
        self._node = node
        self._on_sample = on_clock
        self._warned: set[str] = set()
        self.history = ClockHistory(capacity)
        # Read on every message: a cached flag (ros_time_is_active costs microseconds),
        # updated after each accepted change of use_sim_time.
        self.sim_time = node.get_clock().ros_time_is_active
        node.add_post_set_parameters_callback(self._on_parameters_set)
        self.subscription = node.create_subscription(
            ClockMsg, CLOCK, self._on_clock,
            QoSProfile(depth=CLOCK_QUEUE_DEPTH, reliability=ReliabilityPolicy.BEST_EFFORT),
            raw=True)

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self._node.get_logger().warning(text)

    def _on_parameters_set(self, parameters) -> None:
        if any(parameter.name == 'use_sim_time' for parameter in parameters):
            self.sim_time = self._node.get_clock().ros_time_is_active

    def _on_clock(self, data: bytes, info: dict) -> None:
        """Add one /clock sample (raw CDR and its message info) to the clock history."""
        try:
            value = clock_ns_from_cdr(data)
        except ValueError as error:
            self._warn_once('malformed', f'ignoring a malformed /clock message: {error}')
            return
        if value < 0:
            self._warn_once('negative', f'ignoring a /clock before the epoch ({value} ns)')
            return
        self.history.add(info['received_timestamp'], value)
        if self._on_sample is not None:
            self._on_sample(data, info, value)

    def drain(self) -> None:
        """Take every /clock received so far into the clock history."""
        handle = self.subscription.handle
        with handle:
            while True:
                taken = handle.take_message(ClockMsg, True)
                if taken is None:
                    return
                self._on_clock(*taken)

    def at(self, info: Optional[dict]) -> int:
        """Return the node clock at the reception a message info reports, ns."""
        received = info.get('received_timestamp') if info else None
        if not received:
            return self._node.get_clock().now().nanoseconds
        if not self.sim_time:
            return received
        # Every /clock received before this message is in the history or still in the
        # clock subscription's queue, received after the history's latest.
        if received > self.history.latest_received:
            self.drain()
        return self.history.sim_time_at(received)


__all__ = ['CLOCK_QUEUE_DEPTH', 'ReceptionClock']
