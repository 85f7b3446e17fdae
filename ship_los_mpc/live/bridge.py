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
What the ``foxglove_server`` node decides without ROS: whitelists, names, values, accounting.

Nothing here imports rclpy or foxglove-sdk; the node (``ship_los_mpc.nodes.foxglove_server``)
feeds it names, values and events and acts on the answers.

- Whitelists are regular expressions matched against the whole name (``re.fullmatch``, as
  foxglove_bridge's ``std::regex_match``).
- A node parameter is named ``/<node>.<parameter>`` for Foxglove, as foxglove_bridge names
  it: ``/mpc_controller.horizon``. Node names cannot contain a dot, so the first dot after
  the node splits the two (parameter names may contain dots).
- Parameter values cross as Python values; :func:`to_ros_value` converts a client's value to
  the type the node declared (Foxglove sends a whole-valued number as an integer) or refuses
  it with a reason.
- :class:`SubscriptionBook` counts client subscriptions per topic, so the node subscribes to a
  DDS topic only while at least one client subscribes to it.
- :class:`BridgeStats` counts what reaches the bridge and what is lost where the bridge can
  see it; its key-values go to the bridge's diagnostics status.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import ipaddress
import re
from typing import Any, Iterable, Optional, Sequence

from ship_los_mpc.contract import absolute, BridgeKey

# rcl_interfaces/msg/ParameterType values (the message's constants).
NOT_SET = 0
BOOL = 1
INTEGER = 2
DOUBLE = 3
STRING = 4
BYTE_ARRAY = 5
BOOL_ARRAY = 6
INTEGER_ARRAY = 7
DOUBLE_ARRAY = 8
STRING_ARRAY = 9

#: Foxglove type hint needed to keep a ROS type across the wire (see foxglove.ParameterType).
FOXGLOVE_HINTS = {DOUBLE: 'Float64', DOUBLE_ARRAY: 'Float64Array', BYTE_ARRAY: 'ByteArray'}

#: Encoding of messages on the bridge's channels and of accepted client channels.
MESSAGE_ENCODING = 'cdr'
#: Schema encoding of the channels (the full definition text the recorder writes).
SCHEMA_ENCODING = 'ros2msg'


class ParameterValueError(ValueError):
    """Raise for a client's parameter value that the node's parameter cannot take."""


def is_loopback(address: str) -> bool:
    """
    Return True if ``address`` binds to the loopback interface only.

    ``localhost`` counts as loopback; a host name or ``0.0.0.0`` (every interface) does not.
    """
    if address == 'localhost':
        return True
    try:
        return ipaddress.ip_address(address).is_loopback
    except ValueError:
        return False


class Whitelist:
    """
    Names allowed by a list of regular expressions, each matching the whole name.

    Parameters
    ----------
    patterns : sequence of str
        Regular expressions; an empty list allows nothing.

    """

    def __init__(self, patterns: Sequence[str]) -> None:
        self.patterns = tuple(patterns)
        self._compiled = tuple(re.compile(p) for p in self.patterns)

    def allows(self, name: str) -> bool:
        """Return True if one of the patterns matches ``name`` entirely."""
        return any(pattern.fullmatch(name) for pattern in self._compiled)


def parameter_name(node: str, parameter: str) -> str:
    """
    Return the Foxglove name of a node's parameter: ``/<node>.<parameter>``.

    Parameters
    ----------
    node : str
        Fully qualified node name (``/mpc_controller``); a relative one gets a leading slash.
    parameter : str
        The ROS parameter name (``horizon``, ``qos_overrides./clock.subscription.depth``).

    """
    if not node.startswith('/'):
        node = '/' + node
    return f'{node}.{parameter}'


def split_parameter_name(name: str) -> tuple[str, str]:
    """
    Return ``(node, parameter)`` of a Foxglove parameter name ``/<node>.<parameter>``.

    Raises
    ------
    ValueError
        If the name has no node part, no dot or no parameter part.

    """
    node, dot, parameter = name.partition('.')
    if not dot or not parameter or not node.startswith('/') or len(node) < 2 \
            or node.endswith('/'):
        raise ValueError(f'{name!r} is not a parameter name of the form /<node>.<parameter>')
    return node, parameter


def _is_integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def to_ros_value(ros_type: int, value: Any) -> Any:
    """
    Return a client's value as the Python value of a ROS parameter of type ``ros_type``.

    Parameters
    ----------
    ros_type : int
        The declared type (rcl_interfaces ParameterType constant) of the node's parameter.
    value : Any
        The value the client sent (as foxglove-sdk decodes it): bool, int, float, str,
        bytes or a list of these.

    Raises
    ------
    ParameterValueError
        If the value does not fit the type (an integer parameter set to 2.5, a number for
        a string); the node's parameter keeps its value.

    """
    def refuse(expected: str):
        return ParameterValueError(f'expected {expected}, got {value!r}')

    if ros_type == BOOL:
        if isinstance(value, bool):
            return value
        raise refuse('true or false')
    if ros_type == INTEGER:
        if _is_integer(value):
            return int(value)
        if isinstance(value, float) and value.is_integer():
            return int(value)
        raise refuse('an integer')
    if ros_type == DOUBLE:
        if _is_number(value):
            return float(value)
        raise refuse('a number')
    if ros_type == STRING:
        if isinstance(value, str):
            return value
        raise refuse('a string')
    if ros_type == BYTE_ARRAY:
        if isinstance(value, (bytes, bytearray)):
            return bytes(value)
        raise refuse('bytes')
    if not isinstance(value, (list, tuple)):
        if ros_type in (BOOL_ARRAY, INTEGER_ARRAY, DOUBLE_ARRAY, STRING_ARRAY):
            raise refuse('a list')
        raise ParameterValueError(f'the parameter has no value type that can be set '
                                  f'(type {ros_type})')
    element_type = {BOOL_ARRAY: BOOL, INTEGER_ARRAY: INTEGER, DOUBLE_ARRAY: DOUBLE,
                    STRING_ARRAY: STRING}[ros_type]
    try:
        return [to_ros_value(element_type, element) for element in value]
    except ParameterValueError as error:
        raise ParameterValueError(f'in the list: {error}') from None


def client_channel_refusal(topic: str, encoding: str, schema_name: str,
                           ros_type: Optional[str], enabled: bool,
                           whitelist: Whitelist) -> Optional[str]:
    """
    Return why a client's advertised channel is refused, or None to accept it.

    Parameters
    ----------
    topic : str
        The topic the client advertises, as the client names it.
    encoding : str
        Its message encoding (only ``cdr`` is accepted).
    schema_name : str
        Its schema name (``nav_msgs/msg/Path``; ``nav_msgs/Path`` is accepted).
    ros_type : str or None
        The type of the topic in the graph (``pkg/msg/Type``), None if the graph does
        not have it.
    enabled : bool
        ``allow_client_publish``.
    whitelist : Whitelist
        ``client_topic_whitelist``.

    """
    if not enabled:
        return 'client publishing is disabled on this server (allow_client_publish)'
    name = absolute(topic)
    if not whitelist.allows(name):
        return f'{name} is not in client_topic_whitelist'
    if encoding != MESSAGE_ENCODING:
        return f'{name}: encoding {encoding!r} is not supported (only cdr)'
    if ros_type is None:
        return f'{name} is not a topic of the graph (no type to check the schema against)'
    if normalise_schema_name(schema_name) != ros_type:
        return f"{name}: schema {schema_name!r} is not the topic's type {ros_type}"
    return None


def normalise_schema_name(name: str) -> str:
    """Return ``pkg/msg/Type`` for ``pkg/msg/Type`` or ``pkg/Type`` (other names unchanged)."""
    parts = name.split('/')
    if len(parts) == 2:
        return f'{parts[0]}/msg/{parts[1]}'
    return name


class SubscriptionBook:
    """Client subscriptions per topic: subscribe to DDS on the first, leave on the last."""

    def __init__(self) -> None:
        self._clients: dict[str, set[int]] = {}

    def add(self, client: int, topic: str) -> bool:
        """Record a client's subscription; return True if it is the topic's first."""
        clients = self._clients.setdefault(topic, set())
        first = not clients
        clients.add(client)
        return first

    def remove(self, client: int, topic: str) -> bool:
        """Forget a client's subscription; return True if the topic has no client left."""
        clients = self._clients.get(topic)
        if not clients or client not in clients:
            return False
        clients.discard(client)
        if clients:
            return False
        del self._clients[topic]
        return True

    def topics(self) -> list[str]:
        """Return the topics with at least one subscribed client, sorted."""
        return sorted(self._clients)

    def clients(self) -> set[int]:
        """Return the ids of clients with at least one subscription."""
        return set().union(*self._clients.values()) if self._clients else set()


@dataclass
class BridgeStats:
    """
    Counters of the bridge, reported in its diagnostics status.

    Attributes
    ----------
    forwarded : dict
        Per topic, messages handed to the SDK (sent to every client subscribed then).
    dds_lost : dict
        Per topic, messages published but never received by the bridge (gaps in the
        publisher's sequence numbers while the topic has one publisher): the bridge's
        DDS queue overflowed.
    queue_full : int
        Times the SDK reported a client's send queue full and dropped its oldest
        messages (the SDK reports at most once per 30 s, so this counts episodes).
    clients_connected, clients_disconnected : int
        Client connections registered and unregistered by the SDK.
    invalid_client_messages : int
        Client messages the SDK could not parse (answered by the SDK with an error status).
    refused_client_messages : int
        Client messages refused by the bridge (publishing disabled or not whitelisted,
        schema mismatch, payload not the topic's type).
    client_published : int
        Client messages published to the graph.
    parameter_refusals : int
        Parameter changes refused (by the bridge's switches or by the node).

    """

    forwarded: dict = field(default_factory=dict)
    dds_lost: dict = field(default_factory=dict)
    queue_full: int = 0
    clients_connected: int = 0
    clients_disconnected: int = 0
    invalid_client_messages: int = 0
    refused_client_messages: int = 0
    client_published: int = 0
    parameter_refusals: int = 0
    _last_sequence: dict = field(default_factory=dict)

    def received(self, topic: str, sequence: Optional[int], single_publisher: bool) -> None:
        """Count one message of ``topic`` forwarded, and any sequence gap before it."""
        self.forwarded[topic] = self.forwarded.get(topic, 0) + 1
        if not sequence:
            return
        last = self._last_sequence.get(topic)
        if last is not None and sequence > last + 1 and single_publisher:
            self.dds_lost[topic] = self.dds_lost.get(topic, 0) + sequence - last - 1
        self._last_sequence[topic] = sequence

    def restart(self, topic: str) -> None:
        """Forget the last sequence number of ``topic`` (its subscription was dropped)."""
        self._last_sequence.pop(topic, None)

    def sdk_event(self, message: str) -> Optional[str]:
        """
        Count one log record of foxglove-sdk; return the event it was, or None.

        The SDK logs (messages of foxglove-sdk 0.30): ``Registered client ADDR``,
        ``Unregistered client ADDR``, ``outbox for client ADDR full`` and
        ``Invalid message from ADDR: ...``.
        """
        event = classify_sdk_log(message)
        if event == 'connected':
            self.clients_connected += 1
        elif event == 'disconnected':
            self.clients_disconnected += 1
        elif event == 'queue_full':
            self.queue_full += 1
        elif event == 'invalid_message':
            self.invalid_client_messages += 1
        return event

    @property
    def clients(self) -> int:
        """Return the number of clients connected now."""
        return self.clients_connected - self.clients_disconnected

    def key_values(self, channels: int, subscribed: Iterable[str]) -> list[tuple[str, str]]:
        """Return the diagnostics key-values (strings), totals first, then per topic."""
        subscribed = list(subscribed)
        values = [
            (BridgeKey.CLIENTS, str(self.clients)),
            (BridgeKey.CHANNELS, str(channels)),
            (BridgeKey.SUBSCRIBED_TOPICS, ' '.join(subscribed)),
            (BridgeKey.FORWARDED, str(sum(self.forwarded.values()))),
            (BridgeKey.DDS_LOST, str(sum(self.dds_lost.values()))),
            (BridgeKey.CLIENT_QUEUE_FULL, str(self.queue_full)),
            (BridgeKey.INVALID_CLIENT_MESSAGES, str(self.invalid_client_messages)),
            (BridgeKey.REFUSED_CLIENT_MESSAGES, str(self.refused_client_messages)),
            (BridgeKey.CLIENT_PUBLISHED, str(self.client_published)),
            (BridgeKey.PARAMETER_REFUSALS, str(self.parameter_refusals)),
        ]
        values += [(BridgeKey.DDS_LOST_TOPIC + topic, str(count))
                   for topic, count in sorted(self.dds_lost.items()) if count]
        return values


_SDK_EVENTS = (
    (re.compile(r'^Registered client \S+'), 'connected'),
    (re.compile(r'^Unregistered client \S+'), 'disconnected'),
    (re.compile(r'^outbox for client \S+ full'), 'queue_full'),
    (re.compile(r'^Invalid message from \S+'), 'invalid_message'),
)


def classify_sdk_log(message: str) -> Optional[str]:
    """Return ``connected``, ``disconnected``, ``queue_full``, ``invalid_message`` or None."""
    for pattern, event in _SDK_EVENTS:
        if pattern.match(message):
            return event
    return None


__all__ = ['BridgeStats', 'FOXGLOVE_HINTS', 'MESSAGE_ENCODING', 'ParameterValueError',
           'SCHEMA_ENCODING', 'SubscriptionBook', 'Whitelist', 'classify_sdk_log',
           'client_channel_refusal', 'is_loopback', 'normalise_schema_name',
           'parameter_name', 'split_parameter_name', 'to_ros_value']
