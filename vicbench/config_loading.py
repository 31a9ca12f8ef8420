"""Typed configuration from mappings and YAML: frozen dataclasses, unknown keys rejected.

:func:`from_mapping` builds a (possibly nested) frozen dataclass from a plain
mapping, as read from YAML: nested dataclass fields take nested mappings,
sequences become tuples, and a key that is not a field fails with an error
naming the dotted path and listing the valid keys. :func:`override` applies
dotted-key overrides on an existing config (``{"qp.k_min": [100, 100, 100]}``).
"""

from __future__ import annotations

import dataclasses
import stat
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

from vicbench.errors import ConfigError
from vicbench.validation import check_type

T = TypeVar("T")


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


def from_mapping(cls: type[T], mapping: Mapping[str, Any], path: str = "") -> T:
    """Build dataclass ``cls`` from ``mapping``; unknown keys raise :class:`ConfigError`."""
    if not isinstance(mapping, Mapping):
        raise ConfigError(f"{path or cls.__name__}: expected a mapping, got {type(mapping).__name__}")
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(mapping) - names)
    if unknown:
        where = f"{path}." if path else ""
        raise ConfigError(
            f"{cls.__name__}: unknown key(s) {', '.join(where + str(u) for u in unknown)}; "
            f"valid keys: {', '.join(sorted(names))}"
        )
    types = _field_types(cls)
    kwargs = {
        k: check_type(
            f"{cls.__name__}.{k}", _convert(v, types.get(k, Any), f"{path}.{k}" if path else k), types.get(k, Any)
        )
        for k, v in mapping.items()
    }
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(f"{path or cls.__name__}: {exc}") from exc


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
    unknown = sorted(set(nested) - names)
    if unknown:
        raise ConfigError(
            f"{type(config).__name__}: unknown key(s) {', '.join(unknown)}; valid keys: {', '.join(sorted(names))}"
        )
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


MAX_YAML_BYTES: int = 4 * 1024 * 1024
"""Largest YAML file :func:`load_yaml` reads (4 MiB); configuration files are a few kB."""

MAX_YAML_ALIAS_NODES: int = 10_000
"""Most nodes that aliases (``*name``) may copy into one YAML document: anchors for sharing a
block are fine, a "billion laughs" (aliases of aliases, 10^9 nodes from a few lines) is refused."""

MAX_YAML_DEPTH: int = 64
"""Deepest nesting of mappings and sequences (aliases expanded) in one YAML document."""

_MERGE_TAG = "tag:yaml.org,2002:merge"
_BaseLoader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _StrictLoader(_BaseLoader):  # type: ignore[misc, valid-type]
    """PyYAML's safe loader, refusing a key given twice in one mapping (the last would silently win)."""

    where: str = "YAML"
    paths: dict[int, str]

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == _MERGE_TAG:
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:  # unhashable: the base constructor reports it
                    continue
                line = key_node.start_mark.line + 1
                if first is not None:
                    parent = self.paths.get(id(node), "")
                    text = key_node.value if isinstance(key_node, yaml.ScalarNode) else str(key)
                    name = f"{parent}.{text}" if parent else text
                    raise ConfigError(
                        f"{self.where}: duplicate key {name!r} on lines {first} and {line} "
                        "(each key may appear once in a mapping; remove one)"
                    )
                seen[key] = line
        return super().construct_mapping(node, deep=deep)


def _check_node_budget(root: Any, where: str) -> dict[int, str]:
    """Refuse a document whose aliases expand beyond the budgets; return each mapping's dotted path.

    Walks the composed node graph (an alias is a shared node, so the graph is as
    small as the text) once, computing each collection's expanded size and depth
    with memoisation: bounded work whatever the aliases would expand to.
    """
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    paths: dict[int, str] = {}
    scalars: set[int] = set()
    open_nodes: set[int] = set()
    stack: list[tuple[Any, str, bool]] = [(root, "", False)]
    while stack:
        node, path, leaving = stack.pop()
        nid = id(node)
        if isinstance(node, yaml.MappingNode):
            items = [n for pair in node.value for n in pair]
        elif isinstance(node, yaml.SequenceNode):
            items = node.value
        else:
            scalars.add(nid)
            continue
        if leaving:
            open_nodes.discard(nid)
            total, deepest = 1, 0
            for child in items:
                cid = id(child)
                if cid in size:
                    total += size[cid]
                    deepest = max(deepest, depth[cid])
                else:  # a scalar
                    scalars.add(cid)
                    total += 1
                    deepest = max(deepest, 1)
            size[nid], depth[nid] = total, deepest + 1
            if deepest + 1 > MAX_YAML_DEPTH:
                raise ConfigError(f"{where}: nested deeper than {MAX_YAML_DEPTH} levels (at {path or 'the top'})")
            continue
        if nid in size:
            continue
        if nid in open_nodes:
            raise ConfigError(f"{where}: a recursive alias (an anchor used inside itself, at {path or 'the top'})")
        open_nodes.add(nid)
        stack.append((node, path, True))
        if isinstance(node, yaml.MappingNode):
            paths.setdefault(nid, path)
            for key_node, value_node in reversed(node.value):
                if isinstance(value_node, yaml.CollectionNode) and id(value_node) not in size:
                    key = key_node.value if isinstance(key_node, yaml.ScalarNode) else "?"
                    stack.append((value_node, f"{path}.{key}" if path else str(key), False))
                if isinstance(key_node, yaml.CollectionNode) and id(key_node) not in size:
                    stack.append((key_node, path, False))
        else:
            for i in range(len(items) - 1, -1, -1):
                child = items[i]
                if isinstance(child, yaml.CollectionNode) and id(child) not in size:
                    stack.append((child, f"{path}[{i}]", False))
    copied = size.get(id(root), 1) - len(size) - len(scalars)
    if copied > MAX_YAML_ALIAS_NODES:
        raise ConfigError(
            f"{where}: its aliases (*name) would copy {copied} nodes, more than the {MAX_YAML_ALIAS_NODES} allowed "
            '(a "billion laughs" document); write the values out or use fewer aliases'
        )
    return paths


def parse_yaml(text: str, where: str = "YAML") -> Any:
    """Parse one YAML document with the safe loader; every problem is a :class:`ConfigError` naming ``where``.

    Refused: a syntax error, a key given twice in one mapping (naming the key and
    both lines), aliases expanding to more than :data:`MAX_YAML_ALIAS_NODES` copied
    nodes, nesting deeper than :data:`MAX_YAML_DEPTH`, and recursive aliases.
    """
    loader = _StrictLoader(text)
    loader.where = where
    try:
        root = loader.get_single_node()
        if root is None:
            return None
        loader.paths = _check_node_budget(root, where)
        return loader.construct_document(root)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{where}: not valid YAML ({exc})") from exc
    except RecursionError:
        raise ConfigError(f"{where}: nested too deeply") from None
    finally:
        loader.dispose()


def load_yaml(path: str | Path, what: str | None = None, max_bytes: int = MAX_YAML_BYTES) -> Any:
    """Read a YAML file (UTF-8); every problem raises :class:`ConfigError` naming the file.

    ``what`` names the file's role in the message (``"suite 'x.yaml'"``, ``"--config 'fit.yaml'"``).
    Beyond :func:`parse_yaml`'s checks, the file must be a regular file of at most
    ``max_bytes`` (:data:`MAX_YAML_BYTES`) bytes of UTF-8 text.
    """
    path = Path(path)
    where = what or str(path)
    try:
        if not stat.S_ISREG(path.stat().st_mode):  # a FIFO or a device would block or never end
            raise ConfigError(f"{where}: not a regular file")
        with path.open("rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise ConfigError(f"{where}: cannot read ({exc})") from exc
    if len(data) > max_bytes:
        raise ConfigError(f"{where}: larger than {max_bytes} bytes, too large for a configuration file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{where}: not UTF-8 text ({exc}); YAML files must be UTF-8") from exc
    return parse_yaml(text, where)
