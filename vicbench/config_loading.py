"""Typed configuration from mappings and YAML: frozen dataclasses, unknown keys rejected.

:func:`from_mapping` builds a (possibly nested) frozen dataclass from a plain
mapping, as read from YAML: nested dataclass fields take nested mappings,
sequences become tuples, a field declared with :func:`parsed` first passes its
value through its parser (a suite's ``seeds: 3`` -> ``(0, 1, 2)``), and a key
that is not a field fails with an error naming the dotted path and listing the
valid keys. Every configuration (env params, disturbances, suites, GMM fits, RL
training) loads through it. :func:`override` applies dotted-key overrides on an
existing config (``{"qp.k_min": [100, 100, 100]}``).
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

from vicbench.errors import ConfigError
from vicbench.validation import check_type

T = TypeVar("T")

PARSE_KEY: str = "vicbench.parse"
"""Field metadata key of the parser :func:`from_mapping` applies to a field's raw value (see :func:`parsed`)."""


def parsed(parse: Callable[[Any], Any], default: Any = dataclasses.MISSING, *, default_factory: Any = None) -> Any:
    """A dataclass field whose raw mapping value :func:`from_mapping` passes through ``parse`` first.

    For values a plain annotation cannot say: a count or a list (``seeds: 3``), names or mappings
    (``policies: [LS, {name: OS}]``). ``parse`` returns the field's typed value or raises :class:`ConfigError`.
    """
    if default_factory is not None:
        return dataclasses.field(default_factory=default_factory, metadata={PARSE_KEY: parse})
    return dataclasses.field(default=default, metadata={PARSE_KEY: parse})


def _field_types(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _is_dataclass_type(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _dataclass_in(tp: Any) -> type | None:
    """The dataclass type inside ``tp`` (``X`` or ``X | None``), if any."""
    if _is_dataclass_type(tp):
        return tp
    for arg in typing.get_args(tp):
        if _is_dataclass_type(arg):
            return arg
    return None


def _convert(value: Any, tp: Any, path: str) -> Any:
    inner = _dataclass_in(tp)
    if inner is not None and isinstance(value, Mapping):
        return from_mapping(inner, value, path)
    if isinstance(value, list):
        return tuple(_convert(v, Any, path) for v in value)
    return value


def _unknown_keys(where: str, unknown: list[str], valid: list[str]) -> ConfigError:
    keys = ", ".join(repr(u) for u in unknown)
    return ConfigError(f"{where}: unknown key{'s' if len(unknown) > 1 else ''} {keys}; valid keys: {', '.join(valid)}")


def from_mapping(cls: type[T], mapping: Mapping[str, Any], path: str = "", *, source: str = "") -> T:
    """Build dataclass ``cls`` from ``mapping``; unknown keys and mistyped values raise :class:`ConfigError`.

    Args:
        cls: the (frozen) dataclass.
        mapping: field name -> raw value (nested mappings for nested dataclass fields).
        path: dotted location of ``mapping`` in a larger document (prefixes the messages).
        source: where the mapping comes from (a file name), prefixed to every error.
    """
    try:
        return _from_mapping(cls, mapping, path)
    except ConfigError as exc:
        if source:
            raise ConfigError(f"{source}: {exc}") from None
        raise


def _from_mapping(cls: type[T], mapping: Mapping[str, Any], path: str) -> T:
    where = path or cls.__name__
    if not isinstance(mapping, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {type(mapping).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
    unknown = [str(k) for k in mapping if k not in fields]
    if unknown:
        raise _unknown_keys(where, unknown, list(fields))
    types = _field_types(cls)
    kwargs = {}
    for k, v in mapping.items():
        parse = fields[k].metadata.get(PARSE_KEY)
        if parse is not None:
            v = parse(v)
        tp = types.get(k, Any)
        kwargs[k] = check_type(f"{cls.__name__}.{k}", _convert(v, tp, f"{path}.{k}" if path else k), tp)
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(f"{where}: {exc}") from exc


def override(config: T, overrides: Mapping[str, Any]) -> T:
    """Return ``config`` with dotted-key overrides applied (``"qp.eps": 0.5``)."""
    nested: dict[str, Any] = {}
    for key, value in overrides.items():
        head, _, rest = key.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            nested[head] = value
    names = {f.name for f in dataclasses.fields(config)}  # type: ignore[arg-type]
    unknown = [k for k in nested if k not in names]
    if unknown:
        raise _unknown_keys(type(config).__name__, unknown, [f.name for f in dataclasses.fields(config)])  # type: ignore[arg-type]
    types = _field_types(type(config))
    changes: dict[str, Any] = {}
    for key, value in nested.items():
        current = getattr(config, key)
        if dataclasses.is_dataclass(current) and isinstance(value, Mapping):
            flat = {k: v for k, v in value.items()}
            changes[key] = override(current, flat)
        elif dataclasses.is_dataclass(value) or not isinstance(value, Mapping):
            tp = types.get(key, Any)
            changes[key] = check_type(f"{type(config).__name__}.{key}", _convert(value, tp, key), tp)
        else:
            inner = _dataclass_in(types.get(key, Any))
            if inner is None:
                changes[key] = check_type(f"{type(config).__name__}.{key}", value, types.get(key, Any))
            else:
                changes[key] = from_mapping(inner, value, key)
    try:
        return dataclasses.replace(config, **changes)  # type: ignore[type-var]
    except TypeError as exc:
        raise ConfigError(f"{type(config).__name__}: {exc}") from exc


def load_yaml(path: str | Path, what: str | None = None) -> Any:
    """Read a YAML file (UTF-8); an unreadable file or a syntax error raises :class:`ConfigError` naming it.

    ``what`` names the file's role in the message (``"suite 'x.yaml'"``, ``"--config 'fit.yaml'"``).
    """
    path = Path(path)
    where = what or str(path)
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ConfigError(f"{where}: not valid YAML ({exc})") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{where}: not UTF-8 text ({exc}); YAML files must be UTF-8") from exc
    except OSError as exc:
        raise ConfigError(f"{where}: cannot read ({exc})") from exc
