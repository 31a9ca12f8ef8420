"""Typed configuration from mappings and YAML: frozen dataclasses, unknown keys rejected.

:func:`from_mapping` builds a (possibly nested) frozen dataclass from a plain
mapping, as read from YAML: nested dataclass fields take nested mappings,
sequences become tuples, a field declared with :func:`parsed` first passes its
value through its parser (a suite's ``seeds: 3`` -> ``(0, 1, 2)``), and a key
that is not a field fails with an error naming the dotted path and listing the
valid keys. Every configuration (env params, disturbances, suites, GMM fits, RL
training) loads through it. :func:`override` applies dotted-key overrides on an
existing config (``{"qp.k_min": [100, 100, 100]}``); :func:`merge_params` /
:func:`merge_env_kwargs` merge two layers of env ``params`` (a condition's
defaults and a user's values) key by key.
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


def flatten_overrides(values: Mapping[str, Any], where: str = "params") -> dict[str, Any]:
    """The dotted-key form of a mapping of nested and/or dotted overrides.

    ``{"scene": {"sponge": {"thickness": 0.06}}, "qp.eps": 0.5}`` becomes
    ``{"scene.sponge.thickness": 0.06, "qp.eps": 0.5}``; an empty mapping sets nothing; a key given twice
    (``"a.b"`` and ``{"a": {"b": ...}}``) raises :class:`ConfigError` naming it.
    """
    out: dict[str, Any] = {}

    def walk(prefix: str, mapping: Mapping[Any, Any]) -> None:
        for k, v in mapping.items():
            if not isinstance(k, str) or not k:
                at = f" under {prefix}" if prefix else ""
                raise ConfigError(f"{where}: keys{at} must be non-empty strings, got {k!r}")
            key = f"{prefix}.{k}" if prefix else k
            if isinstance(v, Mapping):
                walk(key, v)
            elif key in out:
                raise ConfigError(f"{where}: {key} is given twice (once dotted, once nested)")
            else:
                out[key] = v

    walk("", values)
    return out


def _unflatten(flat: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in flat.items():
        *heads, last = key.split(".")
        node = out
        for h in heads:
            node = node.setdefault(h, {})
        node[last] = value
    return out


def params_overrides(params: Any, where: str = "params") -> dict[str, Any]:
    """Flat dotted-key overrides of an env ``params`` value: ``None`` (none), a YAML file path (its content) or a
    mapping (nested and/or dotted keys). A dataclass instance raises :class:`ConfigError` (it is complete, not
    a set of overrides)."""
    if params is None:
        return {}
    if isinstance(params, (str, Path)):
        data = load_yaml(params, f"{where} {str(params)!r}")
        if data is None:
            return {}
        if not isinstance(data, Mapping):
            raise ConfigError(f"{where} {str(params)!r}: expected a mapping of parameters, got {type(data).__name__}")
        return flatten_overrides(data, f"{where} {str(params)!r}")
    if isinstance(params, Mapping):
        return flatten_overrides(params, where)
    raise ConfigError(f"{where}: expected a YAML path or a mapping of overrides, got {type(params).__name__}")


def merge_params(base: Any, over: Any, where: str = "params") -> Any:
    """Key-by-key merge of two env ``params`` values, ``over``'s value winning per key.

    Each side is ``None``, a YAML file path, a mapping of (nested and/or dotted) overrides, or a complete params
    dataclass. ``None`` on either side returns the other unchanged (a path stays a path); a dataclass ``over`` is
    complete and wins whole; a dataclass ``base`` gets ``over``'s overrides applied (:func:`override`); otherwise
    the result is the flat dotted-key mapping of both (a file's content inlined), where a key of ``over`` also
    replaces ``base``'s values below it (``scene.sponge`` replaces ``scene.sponge.thickness``).
    """
    if over is None:
        return base
    if base is None:
        return over
    if dataclasses.is_dataclass(over) and not isinstance(over, type):
        return over
    if dataclasses.is_dataclass(base) and not isinstance(base, type):
        return override(base, params_overrides(over, where))
    merged = params_overrides(base, where)
    for key, value in params_overrides(over, where).items():
        for k in [k for k in merged if k.startswith(key + ".")]:
            del merged[k]
        merged[key] = value
    return merged


def merge_env_kwargs(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``gym.make`` keyword arguments ``over`` merged over ``base``: ``over`` wins per key, and ``params`` merge
    key by key (:func:`merge_params`). Returns a fresh dict (values deep-copied)."""
    import copy

    out = copy.deepcopy(dict(base))
    for key, value in over.items():
        if key == "params":
            out[key] = merge_params(out.get(key), copy.deepcopy(value), "params")
        else:
            out[key] = copy.deepcopy(value)
    return out


def override(config: T, overrides: Mapping[str, Any]) -> T:
    """Return ``config`` with overrides applied, key by key: dotted keys (``"qp.eps": 0.5``), nested mappings
    (``{"qp": {"eps": 0.5}}``) or both mixed; a value given for a group and keys below it (``"scene.sponge":
    SpongeContactParams(...)`` and ``"scene.sponge.thickness": 0.06``) apply in that order."""
    name = type(config).__name__
    plain: dict[str, Any] = {}
    below: dict[str, dict[str, Any]] = {}
    for key, value in flatten_overrides(overrides, name).items():
        head, _, rest = key.partition(".")
        if rest:
            below.setdefault(head, {})[rest] = value
        else:
            plain[head] = value
    names = {f.name for f in dataclasses.fields(config)}  # type: ignore[arg-type]
    unknown = [k for k in dict.fromkeys([*plain, *below]) if k not in names]
    if unknown:
        raise _unknown_keys(name, unknown, [f.name for f in dataclasses.fields(config)])  # type: ignore[arg-type]
    types = _field_types(type(config))
    changes: dict[str, Any] = {}
    for key in [*plain, *(k for k in below if k not in plain)]:
        tp = types.get(key, Any)
        current = getattr(config, key)
        if key in plain:
            current = check_type(f"{name}.{key}", _convert(plain[key], tp, key), tp)
        if key in below:
            if dataclasses.is_dataclass(current):
                current = override(current, below[key])
            else:
                inner = _dataclass_in(tp)
                if inner is None:
                    sub = sorted(below[key])[0]
                    raise ConfigError(f"{name}.{key}: not a group of settings, cannot set {key}.{sub}")
                current = from_mapping(inner, _unflatten(below[key]), key)
        changes[key] = current
    try:
        return dataclasses.replace(config, **changes)  # type: ignore[type-var]
    except TypeError as exc:
        raise ConfigError(f"{name}: {exc}") from exc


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
