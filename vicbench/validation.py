"""Boundary validation helpers: broadcast, copy and check arrays and scalars.

These are used at every public boundary (constructors, config loading, env
actions) so that bad input fails early with a message naming the field.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import numbers
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vicbench.errors import ConfigError


def as_vector(name: str, value: Any, size: int, *, finite: bool = True) -> np.ndarray:
    """Return ``value`` as a fresh float64 vector of length ``size``.

    A scalar is broadcast to ``size``. Raises :class:`ConfigError` naming
    ``name`` when the shape is wrong or (with ``finite``) a value is NaN/inf.
    """
    arr = np.array(value, dtype=np.float64, copy=True)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise ConfigError(f"{name}: expected a scalar or shape ({size},), got shape {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name}: values must be finite, got {arr.tolist()}")
    return arr


def check_range(
    name: str,
    value: float,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
) -> float:
    """Check that scalar ``value`` lies in the interval and return it as float.

    ``value`` must be a real number (``int``, ``float`` or a NumPy scalar): a
    string such as ``"5"`` or a bool is a type error, not a number.
    """
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{name}: expected a number, got {value!r} ({type(value).__name__})")
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ConfigError(f"{name}: expected a number that fits in a float64, got {value!r}") from exc
    if not math.isfinite(v) and not (math.isinf(v) and (math.isinf(low) or math.isinf(high))):
        raise ConfigError(f"{name}: expected a finite number, got {v}")
    ok_low = v >= low if low_inclusive else v > low
    ok_high = v <= high if high_inclusive else v < high
    if not (ok_low and ok_high):
        lb = "[" if low_inclusive else "("
        hb = "]" if high_inclusive else ")"
        raise ConfigError(f"{name}: {v} is outside the allowed range {lb}{low}, {high}{hb}")
    return v


def check_count(name: str, value: Any, low: int = 1) -> int:
    """Check that ``value`` is an integer (not a bool) ``>= low`` and return it: worker counts, draws, seeds."""
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(f"{name}: expected an integer >= {low}, got {value!r}")
    return value


def check_all_in_range(
    name: str, arr: np.ndarray, low: float = -math.inf, high: float = math.inf, *, strict_low: bool = False
) -> np.ndarray:
    """Check every element of ``arr`` against a range; return ``arr``."""
    bad = (arr <= low) if strict_low else (arr < low)
    bad |= arr > high
    if np.any(bad):
        op = ">" if strict_low else ">="
        raise ConfigError(f"{name}: every element must be {op} {low} and <= {high}, got {np.asarray(arr).tolist()}")
    return arr


# -- declared field rules: one validator for typed frozen dataclasses ------------------------------

RULE_KEY = "vicbench.rule"


@dataclass(frozen=True)
class FieldRule:
    """Allowed range (or alternatives) of one dataclass field, stored in the field's ``metadata``.

    Attributes:
        low, high: bounds of a number (or of every element of a tuple of numbers).
        low_inclusive, high_inclusive: whether the bounds themselves are allowed.
        choices: the allowed values of a string field (empty: any string).
        why: the reason for the bound, appended to the error message.
    """

    low: float = -math.inf
    high: float = math.inf
    low_inclusive: bool = True
    high_inclusive: bool = True
    choices: tuple[str, ...] = ()
    why: str = ""

    def check(self, name: str, value: Any) -> Any:
        """Check ``value`` (already type-checked) against the rule; return it."""
        if self.choices:
            if value not in self.choices:
                raise ConfigError(f"{name}: {value!r} is not one of {', '.join(repr(c) for c in self.choices)}")
            return value
        if isinstance(value, tuple):
            for i, v in enumerate(value):
                self._check_number(f"{name}[{i}]", v)
            return value
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            self._check_number(name, value)
        return value

    def _check_number(self, name: str, value: float) -> None:
        try:
            v = float(value)
        except OverflowError:  # an int beyond float64: outside any finite range
            v = math.inf if value > 0 else -math.inf
        finite_bounds = math.isfinite(self.low) and math.isfinite(self.high)
        ok_low = v >= self.low if self.low_inclusive else v > self.low
        ok_high = v <= self.high if self.high_inclusive else v < self.high
        if ok_low and ok_high and (math.isfinite(v) or not finite_bounds):
            return
        lb = "[" if self.low_inclusive else "("
        hb = "]" if self.high_inclusive else ")"
        why = f" ({self.why})" if self.why else ""
        text = repr(value) if len(repr(value)) <= 40 else f"{repr(value)[:20]}...({len(repr(value))} digits)"
        raise ConfigError(f"{name}: {text} is outside the allowed range {lb}{self.low}, {self.high}{hb}{why}")


def declared(
    default: Any = dataclasses.MISSING,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
    choices: tuple[str, ...] = (),
    why: str = "",
    default_factory: Any = dataclasses.MISSING,
) -> Any:
    """A dataclass ``field`` carrying its :class:`FieldRule`, checked by :func:`validate_fields`."""
    rule = FieldRule(low, high, low_inclusive, high_inclusive, tuple(choices), why)
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata={RULE_KEY: rule})
    return dataclasses.field(default=default, metadata={RULE_KEY: rule})


def _type_name(tp: Any) -> str:
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is bool:
        return "a bool (true or false)"
    if tp is str:
        return "a string"
    if isinstance(tp, type):
        return f"a {tp.__name__}"
    return str(tp)


def _got(value: Any) -> str:
    text = repr(value)
    if len(text) > 80:
        text = text[:77] + "..."
    return f"{text} ({type(value).__name__})"


def check_type(name: str, value: Any, tp: Any) -> Any:
    """Check ``value`` against the annotation ``tp``; return it normalised (ints as floats for ``float``).

    Understands ``float``, ``int``, ``bool``, ``str``, enums (a member or its value), ``X | None``, ``Literal[...]``,
    ``tuple[X, ...]``, ``tuple[X, Y, Z]`` and dataclass types; anything else passes unchanged.
    A bool is never a number and a string never a number or a bool: ``"5"`` and ``"false"``
    raise :class:`ConfigError` naming ``name``, the expected type and the value received.
    """
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any or tp is object:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        alternatives = [a for a in args if a is not type(None)]
        errors = []
        for alt in alternatives:
            try:
                return check_type(name, value, alt)
            except ConfigError as exc:
                errors.append(exc)
        if len(alternatives) == 1:
            raise errors[0]
        allowed = " or ".join(_type_name(a) for a in alternatives) + (" or null" if type(None) in args else "")
        raise ConfigError(f"{name}: expected {allowed}, got {_got(value)}")
    if origin is typing.Literal:
        if value not in args or isinstance(value, bool) != any(isinstance(a, bool) for a in args if a == value):
            raise ConfigError(f"{name}: {value!r} is not one of {', '.join(repr(a) for a in args)}")
        return value
    if isinstance(tp, type) and issubclass(tp, enum.Enum):  # a string option: its member or the member's value
        allowed = ", ".join(repr(m.value) for m in tp)
        if issubclass(tp, str) and not isinstance(value, str):
            raise ConfigError(f"{name}: expected a string, got {_got(value)}; allowed: {allowed}")
        try:
            return tp(value)
        except ValueError:
            raise ConfigError(f"{name}: {value!r} is not one of {', '.join(repr(m.value) for m in tp)}") from None
    if tp is bool:
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
        raise ConfigError(f"{name}: expected {_type_name(bool)}, got {_got(value)}")
    if tp is int:
        if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
            return int(value)
        raise ConfigError(f"{name}: expected {_type_name(int)}, got {_got(value)}")
    if tp is float:
        if isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)):
            try:
                return float(value)
            except OverflowError:
                raise ConfigError(f"{name}: {value!r} does not fit in a float64") from None
        raise ConfigError(f"{name}: expected {_type_name(float)}, got {_got(value)}")
    if tp is str:
        if isinstance(value, str):
            return value
        raise ConfigError(f"{name}: expected {_type_name(str)}, got {_got(value)}")
    if origin is tuple:
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (Sequence, np.ndarray)):
            raise ConfigError(f"{name}: expected a list, got {_got(value)}")
        items = list(value)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(check_type(f"{name}[{i}]", v, args[0]) for i, v in enumerate(items))
        if args and len(items) != len(args):
            raise ConfigError(f"{name}: expected a list of {len(args)} values, got {len(items)}: {items!r}")
        if not args:
            return tuple(items)
        return tuple(check_type(f"{name}[{i}]", v, a) for i, (v, a) in enumerate(zip(items, args, strict=True)))
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        raise ConfigError(f"{name}: expected a {tp.__name__} (a mapping of its fields), got {_got(value)}")
    return value


def validate_fields(obj: Any) -> None:
    """Check every field of the frozen dataclass ``obj`` against its annotation and its :class:`FieldRule`.

    Values are normalised in place (``int`` -> ``float`` for a ``float`` field, lists -> tuples).
    Errors name ``Class.field``, the value, the allowed type and range.
    """
    cls = type(obj)
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(obj):
        name = f"{cls.__name__}.{f.name}"
        value = check_type(name, getattr(obj, f.name), hints.get(f.name, Any))
        rule = f.metadata.get(RULE_KEY)
        if rule is not None and value is not None:
            value = rule.check(name, value)
        object.__setattr__(obj, f.name, value)
