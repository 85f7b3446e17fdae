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
Publish messages of a fixed layout from cached CDR bytes instead of rebuilding them.

rclpy converts a Python message to C field by field at every publish: about 7 us per
pose of a nav_msgs/Path and 2 us per point of a marker, on top of building the Python
objects (about 35 us for one PoseStamped). The nodes publish several such messages every
step whose layout never changes (the hull, the markers, the predicted path) or that only
grow (the travelled track). These helpers serialise such a message once and afterwards
only write the stamps and numbers that change into a copy of the bytes, which
``Publisher.publish`` sends as they are (``publish_raw``). The bytes are those a normal
publish sends, of the same length (the tests compare both through DDS).

``serialize_message`` can return a few bytes more than the fields take (84 for the 80 of
a JointState with one joint: rmw_serialize reports its size estimate); a normal publish
sends only the fields, and strict decoders (Foxglove's) refuse trailing bytes, so the
templates keep the exact length (:func:`serialize_exactly`).

A template is made from a message whose changing fields hold placeholders:
:data:`PLACEHOLDER_STAMP` in every header stamp to fill and ``placeholder(i)`` in the
i-th float64 to fill. The placeholders are found in the serialised bytes; a template
whose placeholders do not each appear where expected is refused (ValueError).
"""

from __future__ import annotations

from collections import deque
import struct
from typing import Sequence

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from nav_msgs.msg import Path
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Header

#: Stamp written where a template's stamps go (an unlikely pattern of 8 bytes).
PLACEHOLDER_STAMP = TimeMsg(sec=0x5EC0_0A1D, nanosec=0x1A2B_3C4D)
#: Bytes of the CDR encapsulation header before the payload (the alignment origin).
ENCAPSULATION = 4
#: Encapsulation identifiers (second byte) of plain CDR, big and little endian.
_CDR_BIG, _CDR_LITTLE = 0x00, 0x01


def placeholder(index: int) -> float:
    """
    Return the placeholder of the ``index``-th float64 of a template.

    Distinct for every index below 2**20 and far beyond any value a node publishes
    (about -1e300).
    """
    return -1.0e300 * (1.0 + index * 2.0 ** -20)


#: Number of float64 fields of a geometry_msgs/Pose (position x, y, z; orientation x, y,
#: z, w), in the order of :func:`placeholder_pose`.
POSE_VALUES = 7


def placeholder_pose(first: int = 0) -> Pose:
    """Return a Pose holding ``placeholder(first)`` ... ``placeholder(first + 6)``."""
    x, y, z, qx, qy, qz, qw = (placeholder(first + i) for i in range(POSE_VALUES))
    return Pose(position=Point(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def _byte_order(data: bytes) -> str:
    if len(data) < ENCAPSULATION or data[0] != 0 or data[1] not in (_CDR_BIG, _CDR_LITTLE):
        raise ValueError(f'not plain CDR: encapsulation {data[:ENCAPSULATION].hex()}')
    return '<' if data[1] == _CDR_LITTLE else '>'


def serialize_exactly(message) -> bytes:
    """
    Return the CDR bytes of ``message`` without the trailing bytes rmw may add.

    The exact length is the shortest prefix of ``serialize_message``'s bytes that
    deserialises: every field reads its bytes, so one byte less fails. The search goes
    down from the end, one byte at a time (the excess is a few bytes): a deserialiser
    that fails early in the buffer prints its complaint to stderr, one at the end does not.
    """
    data = serialize_message(message)
    length = len(data)
    while length > ENCAPSULATION:
        try:
            deserialize_message(data[:length - 1], type(message))
        except Exception:  # rclpy raises RMWError for a truncated buffer
            break
        length -= 1
    return data[:length]


def _find_all(data: bytes, pattern: bytes) -> list[int]:
    found, start = [], data.find(pattern)
    while start >= 0:
        found.append(start)
        start = data.find(pattern, start + 1)
    return found


class CdrTemplate:
    """
    Serialised message with stamps and float64 fields to fill at each publish.

    Parameters
    ----------
    message : ROS message
        The message, with :data:`PLACEHOLDER_STAMP` in each stamp to fill and
        ``placeholder(i)`` for i in ``range(values)`` in the float64 fields to fill.
    stamps : int
        Number of stamps to fill (each must appear once, 4-byte aligned).
    values : int
        Number of float64 fields to fill (each placeholder must appear once, 8-byte
        aligned).

    Raises
    ------
    ValueError
        If a placeholder is missing, repeated or misaligned.

    """

    def __init__(self, message, stamps: int, values: int) -> None:
        data = serialize_exactly(message)
        order = _byte_order(data)
        # builtin_interfaces/Time: int32 sec, uint32 nanosec.
        self._stamp = struct.Struct(order + 'iI')
        self._value = struct.Struct(order + 'd')
        pattern = self._stamp.pack(PLACEHOLDER_STAMP.sec, PLACEHOLDER_STAMP.nanosec)
        self._stamp_offsets = [offset for offset in _find_all(data, pattern)
                               if (offset - ENCAPSULATION) % 4 == 0]
        if len(self._stamp_offsets) != stamps:
            raise ValueError(f'{len(self._stamp_offsets)} placeholder stamps in the '
                             f'message, {stamps} expected')
        self._value_offsets = []
        for index in range(values):
            offsets = [offset for offset in _find_all(data, self._value.pack(placeholder(
                index))) if (offset - ENCAPSULATION) % 8 == 0]
            if len(offsets) != 1:
                raise ValueError(f'placeholder {index} appears {len(offsets)} times')
            self._value_offsets.append(offsets[0])
        self._data = data

    def fill(self, stamp: TimeMsg, values: Sequence[float] = ()) -> bytes:
        """
        Return the serialised message with ``stamp`` in every stamp and ``values``.

        Parameters
        ----------
        stamp : builtin_interfaces/Time
            Stamp written into every placeholder stamp.
        values : sequence of float
            The float64 fields, in placeholder order (as many as the template has).

        """
        data = bytearray(self._data)
        packed = self._stamp.pack(stamp.sec, stamp.nanosec)
        for offset in self._stamp_offsets:
            data[offset:offset + 8] = packed
        pack_into = self._value.pack_into
        for offset, value in zip(self._value_offsets, values, strict=True):
            pack_into(data, offset, value)
        return bytes(data)


class SerializedPath:
    """
    A nav_msgs/Path that grows by one pose at a time, kept serialised.

    Appending serialises only the new pose; publishing joins the kept bytes, so the cost
    of a publish no longer grows with the number of poses in Python. The oldest poses
    are dropped beyond ``max_poses``. Every pose must be in ``frame_id``, which makes all
    of them the same number of bytes.

    Parameters
    ----------
    frame_id : str
        Frame of the path's header and of every pose.
    max_poses : int
        Most poses kept.

    Raises
    ------
    ValueError
        If the poses' bytes would not be 8-byte aligned, so could not be joined.

    """

    def __init__(self, frame_id: str, max_poses: int) -> None:
        self._frame_id = frame_id
        self._max_poses = max_poses
        # Each pose twice: as the first element of the sequence (its alignment follows
        # the header and the length) and as any later one (8-byte aligned, as alone).
        self._first: deque = deque()
        self._later: deque = deque()
        header = Header(frame_id=frame_id)
        prefix = serialize_exactly(Path(header=header))
        self._length = struct.Struct(_byte_order(prefix) + 'I')
        self._prefix_size = len(prefix)
        pose = PoseStamped(header=header)
        self._first_size = len(serialize_exactly(Path(header=header, poses=[pose]))) - \
            self._prefix_size
        self._later_size = len(serialize_exactly(pose)) - ENCAPSULATION
        if self._later_size % 8 or (self._prefix_size - ENCAPSULATION + self._first_size) % 8:
            raise ValueError(f'poses in frame {frame_id!r} are not 8-byte aligned')

    def __len__(self) -> int:
        """Return the number of poses kept."""
        return len(self._later)

    def append(self, pose: PoseStamped) -> None:
        """
        Append a geometry_msgs/PoseStamped (dropping the oldest beyond ``max_poses``).

        Raises
        ------
        ValueError
            If the pose is not in the path's frame.

        """
        if pose.header.frame_id != self._frame_id:
            raise ValueError(f'pose in frame {pose.header.frame_id!r}, not in the frame '
                             f'of the path, {self._frame_id!r}')
        self._first.append(serialize_message(Path(header=Header(frame_id=self._frame_id),
                                                  poses=[pose]))[
            self._prefix_size:self._prefix_size + self._first_size])
        self._later.append(serialize_message(pose)[
            ENCAPSULATION:ENCAPSULATION + self._later_size])
        if len(self._later) > self._max_poses:
            self._first.popleft()
            self._later.popleft()

    def serialized(self, stamp: TimeMsg) -> bytes:
        """Return the path, its header stamped ``stamp``, as serialised bytes."""
        prefix = serialize_message(Path(header=Header(stamp=stamp, frame_id=self._frame_id)))[
            :self._prefix_size]
        if not self._later:
            return prefix
        head = prefix[:-self._length.size] + self._length.pack(len(self._later))
        later = iter(self._later)
        next(later)
        return b''.join((head, self._first[0], *later))
