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
The private and experimental rclpy APIs the package uses, each behind one small adapter.

rclpy offers no public way to these; a new rclpy may move or change them. Each is used
through this module only, and ``test/test_private_apis.py`` checks every one against the
installed rclpy, so a version that breaks one fails there, by name, not inside a node.
"""

from __future__ import annotations

from typing import Any, Mapping, Optional

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

#: rclpy versions the adapters were checked with (the wheel of requirements-ros.txt).
CHECKED_RCLPY_VERSIONS = ('7.1.6',)

#: Raised by rclpy.init for arguments rcl refuses (a parameter file it cannot read); the
#: C extension's exception, reached through rclpy's private implementation singleton.
RCLError = _rclpy.RCLError


def parameter_overrides(node: Any) -> Mapping[str, Any]:
    """
    Return a node's parameter overrides: ``{name: Parameter}`` of its files and ``-p``.

    rclpy keeps them in the private ``Node._parameter_overrides``; a node needs them to
    refuse an override of a parameter it does not declare (a misspelt name), which rclpy
    alone ignores.
    """
    return node._parameter_overrides


def events_executor(context: Any) -> Optional[Any]:
    """
    Return ``rclpy.experimental.EventsExecutor`` for ``context``, or None without it.

    The events executor (C++, experimental since rclpy 7.1) dispatches each callback
    without rebuilding a wait set. Drive it with ``spin_once(timeout_sec)`` only: in rclpy
    7.1.6 its ``spin()`` and a ``spin_once()`` without a timeout busy-wait and run no
    callback; ``spin_once`` with a timeout returns after one callback.
    """
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # rclpy before 7.1
        return None
    return EventsExecutor(context=context)


__all__ = ['CHECKED_RCLPY_VERSIONS', 'RCLError', 'events_executor', 'parameter_overrides']
