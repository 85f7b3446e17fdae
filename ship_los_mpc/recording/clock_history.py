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
Sim time at the moment a message was received, from a history of ``/clock`` samples.

A recorder's callback may run long after DDS received its message (a backlogged
executor); by then ``/clock`` has moved on, so the node clock read in the callback is
not the sim time of the reception. :class:`ClockHistory` keeps each ``/clock`` sample's
reception time (the middleware's ``received_timestamp``, system clock, ns) with its
value and answers, for a message's reception time, the value of the latest ``/clock``
received at or before it: the node's sim time when the message arrived.

No rclpy import and no clock read: times are arguments.
"""

from __future__ import annotations

from bisect import bisect_right
import struct

from ship_los_mpc.contract import NANOSECONDS_PER_SECOND

#: Default number of /clock samples kept (at 100 Hz sim time run 50x faster than real
#: time, 2 s of wall clock).
DEFAULT_CAPACITY = 10000
_TIME_LE = struct.Struct('<iI')
_TIME_BE = struct.Struct('>iI')


def clock_ns_from_cdr(data: bytes) -> int:
    """
    Return the time of a serialized ``rosgraph_msgs/msg/Clock``, ns.

    Parameters
    ----------
    data : bytes
        The message as CDR (XCDR1 or XCDR2, either byte order) with its 4-byte
        encapsulation header, as a raw subscription receives it.

    Raises
    ------
    ValueError
        If ``data`` is too short to hold a Clock.

    """
    if len(data) < 12:
        raise ValueError(f'a serialized Clock has at least 12 bytes, got {len(data)}')
    # Byte 1 of the encapsulation header: odd for little endian (CDR_LE, PL_CDR_LE, ...).
    layout = _TIME_LE if data[1] & 1 else _TIME_BE
    sec, nanosec = layout.unpack_from(data, 4)
    return sec * NANOSECONDS_PER_SECOND + nanosec


class ClockHistory:
    """
    Map reception times to the sim time of the latest ``/clock`` received by then.

    Parameters
    ----------
    capacity : int
        Samples kept at least (at most twice as many; at least 1); the oldest go first.
        A message received before the oldest sample kept, after older ones were dropped,
        gets that oldest sample's time: the capacity bounds how late a message may be
        processed and still get its exact time.

    """

    def __init__(self, capacity: int = DEFAULT_CAPACITY) -> None:
        if capacity < 1:
            raise ValueError(f'capacity must be at least 1, got {capacity!r}')
        self.capacity = int(capacity)
        # Two flat lists sorted by reception time: bisect compares plain ints in C.
        # Trimmed by half once twice the capacity, so an append is O(1) amortised.
        self._received: list[int] = []
        self._sim: list[int] = []
        self._dropped = False

    def __len__(self) -> int:
        """Return the number of samples kept."""
        return len(self._received)

    @property
    def latest(self) -> int | None:
        """Return the sim time of the latest /clock received, ns; None before the first."""
        return self._sim[-1] if self._sim else None

    @property
    def latest_received(self) -> int:
        """Return the reception time of the latest /clock, ns; -1 before the first."""
        return self._received[-1] if self._received else -1

    def add(self, received_ns: int, sim_ns: int) -> None:
        """
        Add one ``/clock`` sample.

        Parameters
        ----------
        received_ns : int
            When it was received, ns (system clock, the middleware's
            ``received_timestamp``).
        sim_ns : int
            Its value, ns of sim time.

        """
        received = self._received
        if not received or received_ns >= received[-1]:
            received.append(received_ns)
            self._sim.append(sim_ns)
        else:
            # Out of order (several clock publishers): keep the lists sorted by reception.
            index = bisect_right(received, received_ns)
            received.insert(index, received_ns)
            self._sim.insert(index, sim_ns)
        if len(received) >= 2 * self.capacity:
            del received[:-self.capacity]
            del self._sim[:-self.capacity]
            self._dropped = True

    def sim_time_at(self, received_ns: int) -> int:
        """
        Return the sim time, ns, of the latest ``/clock`` received at or before a time.

        Parameters
        ----------
        received_ns : int
            A message's reception time, ns (system clock, as for :meth:`add`).

        Returns
        -------
        int
            That sample's value; 0 if no ``/clock`` had been received by then (the node
            clock before the first /clock, which rosbag2 also records).

        """
        received = self._received
        if not received:
            return 0
        if received_ns >= received[-1]:
            return self._sim[-1]
        index = bisect_right(received, received_ns)
        if index:
            return self._sim[index - 1]
        return self._sim[0] if self._dropped else 0


__all__ = ['ClockHistory', 'DEFAULT_CAPACITY', 'clock_ns_from_cdr']
