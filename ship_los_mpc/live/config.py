"""
Parameters of the Foxglove WebSocket bridge (node ``foxglove_server``).

Defined with :func:`ship_los_mpc.core.config.item` like every other group. The three
whitelists are arrays of strings (regular expressions), a kind the core framework (arrays of
numbers only) does not coerce or check, so :func:`build_server_config` validates them here
and every other item with the core's ``coerce``/``check``. Every item is read-only: the
server is configured once, at start-up.
"""

from __future__ import annotations

from dataclasses import dataclass
import re
from typing import Any, Mapping

from ship_los_mpc.contract import absolute, GUIDANCE_WAYPOINTS
from ship_los_mpc.core.config import check, coerce, ConfigError, item, iter_items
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
    topic_whitelist: tuple = item(('.*',), '1', 'Regular expressions; a topic is advertised '
                                  'to clients if its absolute name matches one of them '
                                  'entirely', read_only=True)
    param_whitelist: tuple = item(('.*',), '1', 'Regular expressions; a node parameter is '
                                  'shown to clients if its name (without the node) matches '
                                  'one of them entirely', read_only=True)
    allow_parameter_set: bool = item(False, '1', 'Let clients set node parameters (otherwise '
                                     'they can only list, get and subscribe)', read_only=True)
    allow_client_publish: bool = item(False, '1', 'Let clients publish to the topics of '
                                      'client_topic_whitelist', read_only=True)
    client_topic_whitelist: tuple = item(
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


def check_patterns(name: str, value: Any) -> tuple[str, ...]:
    """
    Return ``value`` as a tuple of regular expressions, or raise ConfigError.

    Parameters
    ----------
    name : str
        Parameter name for messages.
    value : Any
        A sequence of strings, each a valid Python regular expression (may be empty: then
        nothing matches).

    """
    if isinstance(value, (str, bytes)) or not hasattr(value, '__iter__'):
        raise ConfigError(name, f'expected a list of regular expressions, got {value!r}')
    patterns = tuple(value)
    for pattern in patterns:
        if not isinstance(pattern, str):
            raise ConfigError(name, f'{pattern!r} is not a string')
        try:
            re.compile(pattern)
        except re.error as error:
            raise ConfigError(name, f'{pattern!r} is not a regular expression: '
                              f'{error}') from None
    return patterns


def build_server_config(values: Mapping[str, Any]) -> ServerConfig:
    """
    Build a validated :class:`ServerConfig` from ``{item: value}``.

    Missing items take their defaults; unknown names raise ConfigError.
    """
    known = {name: (kind, spec) for name, kind, _, spec in iter_items(ServerConfig)}
    for key in values:
        if key not in known:
            raise ConfigError(key, 'unknown parameter')
    kwargs = {}
    for name, (kind, spec) in known.items():
        if name not in values:
            continue
        if name in PATTERN_ITEMS:
            kwargs[name] = check_patterns(name, values[name])
            continue
        value = coerce(name, kind, values[name])
        check(name, kind, value, spec)
        kwargs[name] = value
    config = ServerConfig(**kwargs)
    config.validate()
    return config


__all__ = ['PATTERN_ITEMS', 'ServerConfig', 'build_server_config', 'check_patterns']
