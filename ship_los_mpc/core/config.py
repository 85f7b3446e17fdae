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
Define configuration items once: unit, bounds, description and validation.

Every tunable value of the package is a field of a frozen dataclass made with
:func:`item`. The ROS layer derives parameter declarations, descriptors and
run-time validation from the same fields (``ship_los_mpc.nodes.parameters``);
the offline runner builds the same dataclasses from the same YAML file. Nothing
else defines a default, a range or a unit.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, is_dataclass, MISSING, replace
import math
import typing
from typing import Any, Iterator, Mapping


class ConfigError(ValueError):
    """
    Raise for a configuration value that is missing, of the wrong type or out of range.

    Parameters
    ----------
    name : str
        Fully qualified parameter name, for example ``mpc.horizon``.
    reason : str
        Human readable explanation.

    """

    def __init__(self, name: str, reason: str) -> None:
        super().__init__(f'{name}: {reason}')
        self.name = name
        self.reason = reason


@dataclass(frozen=True)
class Spec:
    """
    Describe one configuration item.

    Attributes
    ----------
    unit : str
        SI unit (``rad``, ``m``, ``s``, ``1`` for dimensionless).
    description : str
        One sentence for users; shown by ``ros2 param describe``.
    low, high : float or None
        Inclusive bounds for numbers (for arrays: every element).
    read_only : bool
        True where a change at run time is unsafe (the node must restart).
    choices : tuple of str or None
        Allowed values of a string item.
    length : int or None
        Required length of an array item (``None``: any length >= min_length).
    min_length : int
        Minimum array length.
    exclusive_low : bool
        True if ``low`` itself is not allowed (``R > 0``).

    """

    unit: str
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] | None = None
    length: int | None = None
    min_length: int = 0
    exclusive_low: bool = False


def item(default: Any, unit: str, description: str, *, low: float | None = None,
         high: float | None = None, read_only: bool = False,
         choices: tuple[str, ...] | None = None, length: int | None = None,
         min_length: int = 0, exclusive_low: bool = False) -> Any:
    """
    Return a dataclass field carrying its :class:`Spec`.

    Array defaults are given as tuples (the dataclasses are frozen).
    """
    spec = Spec(unit=unit, description=description, low=low, high=high,
                read_only=read_only, choices=choices, length=length,
                min_length=min_length, exclusive_low=exclusive_low)
    return field(default=default, metadata={'spec': spec})


def spec_of(f) -> Spec:
    """Return the :class:`Spec` of a dataclass field."""
    return f.metadata['spec']


class StringArray(tuple):
    """
    The kind of an item whose value is an array of strings, annotated ``tuple[str, ...]``.

    Other tuple items are arrays of numbers (kind ``tuple``).
    """


def _base_type(cls, f) -> type:
    hints = typing.get_type_hints(cls)
    hint = hints[f.name]
    origin = typing.get_origin(hint)
    if origin is tuple:
        return StringArray if typing.get_args(hint)[:1] == (str,) else tuple
    return hint


def item_type(cls, name: str) -> type:
    """
    Return the value type of item ``name`` of config class ``cls``.

    One of ``float``, ``int``, ``bool``, ``str``, ``tuple`` (array of float) or
    :class:`StringArray` (array of str).
    """
    for f in fields(cls):
        if f.name == name:
            return _base_type(cls, f)
    raise KeyError(name)


def iter_items(cls) -> Iterator[tuple[str, type, Any, Spec]]:
    """Yield ``(name, type, default, spec)`` for each item of config class ``cls``."""
    for f in fields(cls):
        if 'spec' not in f.metadata:
            continue
        factory = typing.cast(typing.Callable[[], Any], f.default_factory)
        default = f.default if f.default is not MISSING else factory()
        yield f.name, _base_type(cls, f), default, spec_of(f)


def _to_float(name: str, value: int | float) -> float:
    try:
        return float(value)
    except OverflowError:
        # YAML reads a long run of digits as an int that no float can hold.
        raise ConfigError(name, f'an integer of {len(str(abs(value)))} digits is too large '
                          'for a number') from None


def coerce(name: str, kind: type, value: Any) -> Any:
    """Convert ``value`` to ``kind`` without losing information, or raise ConfigError."""
    if kind is bool:
        if isinstance(value, bool):
            return value
        raise ConfigError(name, f'expected true or false, got {value!r}')
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(name, f'expected an integer, got {value!r}')
        return int(value)
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(name, f'expected a number, got {value!r}')
        return _to_float(name, value)
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(name, f'expected a string, got {value!r}')
        return value
    if kind is tuple:
        if isinstance(value, (str, bytes)) or not hasattr(value, '__iter__'):
            raise ConfigError(name, f'expected a list of numbers, got {value!r}')
        out = []
        for element in value:
            if isinstance(element, bool) or not isinstance(element, (int, float)):
                raise ConfigError(name, f'expected a list of numbers, got element {element!r}')
            out.append(_to_float(name, element))
        return tuple(out)
    if kind is StringArray:
        if isinstance(value, (str, bytes)) or not hasattr(value, '__iter__'):
            raise ConfigError(name, f'expected a list of strings, got {value!r}')
        strings = tuple(value)
        for element in strings:
            if not isinstance(element, str):
                raise ConfigError(name, f'expected a list of strings, got element '
                                  f'{element!r}')
        return strings
    raise TypeError(f'unsupported config type {kind!r} for {name}')


def check(name: str, kind: type, value: Any, spec: Spec) -> None:
    """Raise ConfigError unless ``value`` (already coerced) satisfies ``spec``."""
    values: tuple = ()
    if kind in (int, float):
        values = (value,)
    elif kind in (tuple, StringArray):
        if spec.length is not None and len(value) != spec.length:
            raise ConfigError(name, f'expected {spec.length} values, got {len(value)}')
        if len(value) < spec.min_length:
            raise ConfigError(name, f'expected at least {spec.min_length} values, '
                              f'got {len(value)}')
        values = value if kind is tuple else ()
    elif kind is str and spec.choices is not None and value not in spec.choices:
        raise ConfigError(name, f'{value!r} is not one of {", ".join(spec.choices)}')
    for v in values:
        # Python ints are always finite, and math.isfinite cannot take a huge one.
        if not isinstance(v, int) and not math.isfinite(v):
            raise ConfigError(name, f'{v!r} is not finite')
        if spec.low is not None:
            if spec.exclusive_low and v <= spec.low:
                raise ConfigError(name, f'{v!r} must be greater than {spec.low} {spec.unit}')
            if v < spec.low:
                raise ConfigError(name, f'{v!r} is below the minimum {spec.low} {spec.unit}')
        if spec.high is not None and v > spec.high:
            raise ConfigError(name, f'{v!r} is above the maximum {spec.high} {spec.unit}')


def build(cls, values: Mapping[str, Any], prefix: str = '', strict: bool = True):
    """
    Build config ``cls`` from a flat mapping of item name to value.

    Parameters
    ----------
    cls : type
        A config dataclass made of :func:`item` fields.
    values : Mapping[str, Any]
        Item values by name (without ``prefix``); missing items take their default.
    prefix : str
        Prefix used in error messages (for example ``mpc.``).
    strict : bool
        Raise ConfigError for names that are not items of ``cls``.

    Returns
    -------
    cls
        The validated configuration (``cls.validate`` is called if it exists).

    """
    known = {name: (kind, spec) for name, kind, _, spec in iter_items(cls)}
    if strict:
        for key in values:
            if key not in known:
                raise ConfigError(prefix + key, 'unknown parameter')
    kwargs = {}
    for name, (kind, spec) in known.items():
        if name in values:
            value = coerce(prefix + name, kind, values[name])
            check(prefix + name, kind, value, spec)
            kwargs[name] = value
    config = cls(**kwargs)
    for name, kind, _, spec in iter_items(cls):
        check(prefix + name, kind, getattr(config, name), spec)
    validate = getattr(config, 'validate', None)
    if validate is not None:
        try:
            validate()
        except ConfigError as exc:
            raise ConfigError(prefix + exc.name, exc.reason) from None
    return config


def updated(config, changes: Mapping[str, Any], prefix: str = ''):
    """
    Return a copy of ``config`` with ``changes`` applied and validated as a whole.

    The original is untouched, so a rejected change leaves the old value in force
    and an accepted one is swapped in atomically (no torn update).
    """
    cls = type(config)
    values = {name: getattr(config, name) for name, *_ in iter_items(cls)}
    values.update(changes)
    return build(cls, values, prefix=prefix)


def as_dict(config) -> dict[str, Any]:
    """Return the items of ``config`` as a plain dict (arrays as lists)."""
    assert is_dataclass(config)
    out = {}
    for name, kind, _, _ in iter_items(type(config)):
        value = getattr(config, name)
        out[name] = list(value) if kind in (tuple, StringArray) else value
    return out


__all__ = ['ConfigError', 'Spec', 'StringArray', 'item', 'iter_items', 'item_type', 'coerce',
           'check', 'build', 'updated', 'as_dict', 'replace']
