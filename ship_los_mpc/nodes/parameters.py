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
Declare a node's parameters from the core configuration dataclasses and keep them valid.

Every item of a configuration group (``ship_los_mpc.core.settings``) becomes one ROS
parameter of the same name, with a descriptor derived from its :class:`~ship_los_mpc.core.
config.Spec`: the unit in the description, the bounds as a FloatingPointRange or
IntegerRange, the allowed strings and array lengths as additional constraints, and
``read_only`` where a live change is unsafe.

At start-up the values (defaults, then the parameter file and ``-p`` overrides) are
checked with the same :func:`~ship_los_mpc.core.config.coerce` / ``check`` / ``build`` the
offline runner uses, so a file is accepted or refused identically by both and an integer
written for a float (``lookahead: 5``) is accepted as the offline loader accepts it. A
refused value raises :class:`~ship_los_mpc.core.config.ConfigError` naming the parameter;
so does a value for a parameter the node does not have (a misspelt name), which rclpy
alone would ignore.

At run time (``ros2 param set``, the SetParameters services) rclpy first refuses read-only
items, wrong types and values outside the descriptor range; the on-set callback then
validates the whole new configuration with :func:`~ship_los_mpc.core.config.updated` and
refuses it with the ConfigError text as the reason. An accepted change is swapped in as one
new immutable configuration object after rclpy has stored the values; nodes pick it up at
their next step, so a step never sees half of a change.
"""

from __future__ import annotations

import sys
from typing import Any, Callable, Iterable, Mapping, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.node import Node
from rclpy.parameter import Parameter

from ship_los_mpc.core.config import build, check, coerce, ConfigError, iter_items, Spec, \
    StringArray, updated
from ship_los_mpc.core.settings import SharedConfig
from ship_los_mpc.nodes.rclpy_private import parameter_overrides

#: Words used in messages for each item kind.
KIND_WORDS = {float: 'a number', int: 'an integer', bool: 'true or false', str: 'a string',
              tuple: 'a list of numbers', StringArray: 'a list of strings'}
#: rclpy type of an empty array item (rclpy cannot infer it from the value).
EMPTY_ARRAY_TYPES = {tuple: Parameter.Type.DOUBLE_ARRAY,
                     StringArray: Parameter.Type.STRING_ARRAY}

#: Prefixes of parameters rclpy declares on request (QoS overrides of publishers).
ROS_PARAMETER_PREFIXES = ('qos_overrides.',)

#: Called with the new configurations of all groups (by class) before a change is
#: accepted; raises ConfigError to refuse it (relations between groups).
CheckFunction = Callable[[Mapping[type, Any]], None]


def _format_number(value: float) -> str:
    return f'{value:g}'


def constraint_text(kind: type, spec: Spec) -> str:
    """
    Return the human-readable constraints of an item for its descriptor.

    Parameters
    ----------
    kind : type
        Item type: float, int, bool, str, tuple (array of float) or StringArray.
    spec : Spec
        The item's specification.

    Returns
    -------
    str
        For example ``'> 0 m'``, ``'one of: paper, crab'`` or
        ``'4 values, each in [0, 1e+06] 1'``; empty if there is no constraint.

    """
    parts = []
    if kind is str and spec.choices is not None:
        parts.append('one of: ' + ', '.join(spec.choices))
    if kind in (tuple, StringArray):
        if spec.length is not None:
            parts.append(f'{spec.length} values')
        elif spec.min_length:
            parts.append(f'at least {spec.min_length} values')
    if kind in (float, int, tuple) and (spec.low is not None or spec.high is not None):
        each = 'each ' if kind is tuple else ''
        if spec.low is not None and spec.high is not None:
            opening = '(' if spec.exclusive_low else '['
            parts.append(f'{each}in {opening}{_format_number(spec.low)}, '
                         f'{_format_number(spec.high)}] {spec.unit}')
        elif spec.low is not None:
            sign = '>' if spec.exclusive_low else '>='
            parts.append(f'{each}{sign} {_format_number(spec.low)} {spec.unit}')
        else:
            parts.append(f'{each}<= {_format_number(spec.high)} {spec.unit}')
    if kind in (float, tuple):
        parts.append('finite')
    return ', '.join(parts)


def descriptor_for(name: str, kind: type, spec: Spec) -> ParameterDescriptor:
    """
    Return the ParameterDescriptor of one configuration item.

    Parameters
    ----------
    name : str
        Parameter name.
    kind : type
        Item type: float, int, bool, str, tuple (array of float) or StringArray.
    spec : Spec
        The item's specification.

    Returns
    -------
    rcl_interfaces.msg.ParameterDescriptor
        Description with the unit in brackets, range for scalar numbers (arrays carry
        their element bounds in ``additional_constraints``), read-only flag.

    """
    descriptor = ParameterDescriptor(
        name=name, description=f'{spec.description} [{spec.unit}]',
        additional_constraints=constraint_text(kind, spec), read_only=spec.read_only)
    if kind is float and (spec.low is not None or spec.high is not None):
        low = spec.low if spec.low is not None else -sys.float_info.max
        high = spec.high if spec.high is not None else sys.float_info.max
        descriptor.floating_point_range = [FloatingPointRange(
            from_value=float(low), to_value=float(high), step=0.0)]
    elif kind is int and (spec.low is not None or spec.high is not None):
        low = int(spec.low) if spec.low is not None else -2**63
        high = int(spec.high) if spec.high is not None else 2**63 - 1
        descriptor.integer_range = [IntegerRange(from_value=low, to_value=high, step=0)]
    return descriptor


def to_parameter_value(kind: type, value: Any) -> Any:
    """Return a configuration value in the form rclpy declares (arrays as lists)."""
    if kind is tuple:
        return [float(v) for v in value]
    if kind is StringArray:
        return [str(v) for v in value]
    return value


def from_parameter_value(value: Any) -> Any:
    """Return an rclpy parameter value in the form the configuration accepts."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    try:
        return list(value)
    except TypeError:
        return value


class NodeParameters:
    """
    Parameters of a node derived from one or more configuration groups.

    Parameters
    ----------
    node : rclpy.node.Node
        The node to declare the parameters on.
    groups : sequence of type
        Configuration dataclasses (``SharedConfig``, ``ControllerConfig``, ...); their item
        names must not overlap.
    check_function : callable, optional
        Called with ``{class: config}`` of every group, at start-up and before a live
        change is accepted; raises ConfigError for relations across groups or with the
        node's own resources (a route that cannot be built).
    on_change : callable, optional
        Called without arguments after a live change has been accepted and stored.

    Raises
    ------
    ConfigError
        At start-up, for a value of the wrong type, out of range, or refused by ``check``.

    """

    def __init__(self, node: Node, groups: Sequence[type],
                 check_function: CheckFunction | None = None,
                 on_change: Callable[[], None] | None = None) -> None:
        self._node = node
        self._on_change = on_change
        self._groups = tuple(groups)
        self._check = check_function
        self._owner: dict[str, tuple[type, type, Spec]] = {}
        for cls in self._groups:
            for name, kind, _, spec in iter_items(cls):
                if name in self._owner:
                    raise ValueError(f'parameter {name} is defined by two groups')
                self._owner[name] = (cls, kind, spec)
        configs = {}
        for cls in self._groups:
            values = {name: self._declare(name, kind, default, spec)
                      for name, kind, default, spec in iter_items(cls)}
            configs[cls] = build(cls, values)
        self._refuse_unknown_overrides()
        if self._check is not None:
            self._check(configs)
        self._configs = configs
        self._pending: dict[type, Any] | None = None
        self._version = 0
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._commit)

    def _declare(self, name: str, kind: type, default: Any, spec: Spec) -> Any:
        """Declare one item and return its validated start-up value."""
        # A dynamically typed probe reads the override whatever its type, so the value
        # is judged by the same rules (and messages) as the offline loader's.
        probe = self._node.declare_parameter(
            name, to_parameter_value(kind, default), ParameterDescriptor(dynamic_typing=True))
        raw = from_parameter_value(probe.value)
        self._node.undeclare_parameter(name)
        if raw is None:
            raise ConfigError(name, f'has no value: expected {KIND_WORDS[kind]} '
                              f'({spec.unit})')
        value = coerce(name, kind, raw)
        check(name, kind, value, spec)
        if kind in EMPTY_ARRAY_TYPES and not value:
            array_type = EMPTY_ARRAY_TYPES[kind]
            self._node.declare_parameter(name, array_type, descriptor_for(name, kind, spec))
            self._node.set_parameters([Parameter(name, array_type, [])])
        else:
            self._node.declare_parameter(name, to_parameter_value(kind, value),
                                         descriptor_for(name, kind, spec),
                                         ignore_override=True)
        return value

    def _refuse_unknown_overrides(self) -> None:
        """Raise ConfigError for a file or ``-p`` value that no parameter of the node takes."""
        # rclpy silently ignores overrides of undeclared parameters, so a misspelt name
        # would run with the default. Shared items are allowed in every node: the ``/**``
        # section of a graph's file holds them and rclpy hands that section to all nodes.
        shared = {name for name, *_ in iter_items(SharedConfig)}
        for name in sorted(parameter_overrides(self._node)):
            if not (self._node.has_parameter(name) or name in shared
                    or name.startswith(ROS_PARAMETER_PREFIXES)):
                raise ConfigError(name, 'unknown parameter')

    @property
    def version(self) -> int:
        """Return a counter incremented by every accepted live change."""
        return self._version

    @property
    def configs(self) -> dict[type, Any]:
        """Return the configuration in force as ``{class: config}`` (a consistent copy)."""
        return dict(self._configs)

    def get(self, cls: type) -> Any:
        """Return the configuration of group ``cls`` in force."""
        return self._configs[cls]

    def names(self) -> Iterable[str]:
        """Return the parameter names this object manages."""
        return self._owner.keys()

    def _validate(self, parameters: list[Parameter]) -> SetParametersResult:
        changes: dict[type, dict[str, Any]] = {}
        for parameter in parameters:
            owner = self._owner.get(parameter.name)
            if owner is None:
                continue
            changes.setdefault(owner[0], {})[parameter.name] = from_parameter_value(
                parameter.value)
        if not changes:
            self._pending = None
            return SetParametersResult(successful=True)
        new = dict(self._configs)
        try:
            for cls, values in changes.items():
                new[cls] = updated(self._configs[cls], values)
            if self._check is not None:
                self._check(new)
        except ConfigError as error:
            self._pending = None
            return SetParametersResult(successful=False, reason=str(error))
        self._pending = new
        return SetParametersResult(successful=True)

    def _commit(self, parameters: list[Parameter]) -> None:
        # rclpy calls this only after every on-set callback accepted and the values are
        # stored, so the node never runs a configuration ROS does not report.
        if self._pending is not None:
            self._configs = self._pending
            self._pending = None
            self._version += 1
            if self._on_change is not None:
                self._on_change()


__all__ = ['NodeParameters', 'descriptor_for', 'constraint_text', 'to_parameter_value',
           'from_parameter_value', 'ConfigError', 'KIND_WORDS']
