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
Parameters of the Foxglove WebSocket bridge (node ``foxglove_server``).

Defined with :func:`ship_los_mpc.core.config.item` like every other group and built with
its ``build``; the three whitelists are arrays of strings (``tuple[str, ...]``), each a
regular expression, which :meth:`ServerConfig.validate` compiles. Every item is read-only:
the server is configured once, at start-up.
"""

from __future__ import annotations

from dataclasses import dataclass
import re
from typing import Sequence

from ship_los_mpc.contract import absolute, GUIDANCE_WAYPOINTS
from ship_los_mpc.core.config import ConfigError, item
from ship_los_mpc.live.bridge import is_loopback

#: Items whose value is an array of regular expressions.
PATTERN_ITEMS = ('topic_whitelist', 'param_whitelist', 'client_topic_whitelist')


@dataclass(frozen=True)
class ServerConfig:
    """Parameters of the Foxglove WebSocket bridge (node ``foxglove_server``)."""

    address: str = item('127.0.0.1', '1', 'Address the WebSocket server binds to; one '
                        'that is not a loopback address needs allow_remote', read_only=True)
    allow_remote: bool = item(False, '1', 'Allow binding to an address that is not a '
                              'loopback address (whoever can connect sees the graph)',
                              read_only=True)
    port: int = item(8765, '1', 'TCP port of the WebSocket server (0: any free port)',
                     low=0, high=65535, read_only=True)
    topic_whitelist: tuple[str, ...] = item(
        ('.*',), '1', 'Regular expressions; a topic is advertised to clients if its absolute '
        'name matches one of them entirely', read_only=True)
    param_whitelist: tuple[str, ...] = item(
        ('.*',), '1', 'Regular expressions; a node parameter is shown to clients if its name '
        '(without the node) matches one of them entirely', read_only=True)
    allow_parameter_set: bool = item(False, '1', 'Let clients set node parameters (otherwise '
                                     'they can only list, get and subscribe)', read_only=True)
    allow_client_publish: bool = item(False, '1', 'Let clients publish to the topics of '
                                      'client_topic_whitelist', read_only=True)
    client_topic_whitelist: tuple[str, ...] = item(
        (re.escape(absolute(GUIDANCE_WAYPOINTS)),), '1', 'Regular expressions; topics '
        'clients may publish to when allow_client_publish is true', read_only=True)
    send_queue_size: int = item(1024, '1', 'Messages buffered per client (the SDK drops the '
                                'oldest data message when full, and disconnects a client '
                                'whose control queue of the same size fills)', low=16,
                                high=1000000, read_only=True)
    queue_depth: int = item(10, '1', 'DDS subscription queue depth (keep last) per '
                            'forwarded topic', low=1, high=100000, read_only=True)
    discovery_interval: float = item(0.5, 's', 'Wall-clock period of the graph scan that '
                                     'advertises topics as they appear', low=0.05, high=60.0,
                                     read_only=True)
    diagnostics_period: float = item(1.0, 's', 'Wall-clock period of the bridge status on '
                                     'diagnostics', low=0.1, high=600.0, read_only=True)
    parameter_timeout: float = item(2.0, 's', "Longest wall-clock wait for a node's "
                                    'parameter service', low=0.1, high=60.0, read_only=True)

    def validate(self) -> None:
        """Check the whitelists and that a remote address is explicitly allowed."""
        for name in PATTERN_ITEMS:
            check_patterns(name, getattr(self, name))
        if not is_loopback(self.address) and not self.allow_remote:
            raise ConfigError('address', f'{self.address!r} is not a loopback address; set '
                              'allow_remote to true to serve other machines')


def check_patterns(name: str, patterns: Sequence[str]) -> None:
    """
    Raise ConfigError unless every pattern is a valid regular expression.

    Parameters
    ----------
    name : str
        Parameter name for messages.
    patterns : sequence of str
        Python regular expressions (an empty list is valid: nothing matches).

    """
    for pattern in patterns:
        try:
            re.compile(pattern)
        except re.error as error:
            raise ConfigError(name, f'{pattern!r} is not a regular expression: '
                              f'{error}') from None


__all__ = ['PATTERN_ITEMS', 'ServerConfig', 'check_patterns']
