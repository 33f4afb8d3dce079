"""One typed path for every value of a scenario (README, "Scenario files" and "When
things go wrong"): the file's values and `--set` values are read by the same parser,
checked against the same schema by the same rules, and loaded by Drake's
`yaml_load_typed`.

- `read_document(filename, name)` reads a file of named entries in one pass of
  libyaml's event parser: it refuses a file that is too large, not UTF-8 text, not a
  mapping of names, with a duplicate key at any depth (a duplicate scenario name
  included) or nested too deeply, and builds YAML nodes only for the entry asked for
  (and for anchors, which an entry may use), so a large file is parsed once.
- `check_node(node, schema, path)` checks a node tree against a schema (dataclasses,
  Drake's serialisable structs, `Optional`, `Union` chosen by a `!Tag`, `list`,
  `dict`, numbers, booleans, text) with the rules `yaml_load_typed` applies, so that
  every error names the field path: unknown fields, wrong kinds (`chaser: 5`), wrong
  scalar types (`duration: true`, `mass: yes`, `stop_on_docking: maybe`), unknown
  tags, random distributions (`!Uniform`, `!UniformVector`, `!Gaussian`: a scenario is
  deterministic), vectors of the wrong size, Python tags (`!!python/...`).
- `load_node(node, schema, path)` checks and loads a node; `set_path(obj, path, value)`
  applies one override to a loaded object: the object is dumped (every field
  explicit), the value is put at the path as a YAML node (`YamlText` is parsed exactly
  as the file is; a mapping merges into the mapping there), and the whole is checked
  and loaded again.

Errors are `ScenarioError(path, message)`.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import types
import typing
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from docksim_drake.core.errors import UserError

_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)

MAX_FILE_BYTES = 16_000_000  # Largest scenario file read [bytes].
MAX_ENTRY_NODES = 20_000  # Most YAML nodes in one scenario entry (a scenario has ~100).
MAX_DEPTH = 64  # Deepest nesting of an entry (a scenario has 6 levels).

_CORE = "tag:yaml.org,2002:"
_SCALAR_TAGS = {_CORE + t for t in ("str", "int", "float", "bool", "null", "timestamp", "binary")}
_CONTAINER_TAGS = {_CORE + "seq", _CORE + "map", _CORE + "omap", _CORE + "set"}
# Drake's variants a scenario may use, by tag (the others are random distributions).
_DRAKE_VARIANTS = {"Identity", "Rpy", "AngleAxis"}
_RANDOM = re.compile(r"^(Gaussian|Uniform)")
_SIZED = re.compile(r"𝓣(\d+)𝓤$")


class ScenarioError(UserError, ValueError):
    """A scenario that cannot be run; the message names the offending field, or the
    role of the input at fault (core.errors.ROLES: `path` a role, or `role` given)."""

    def __init__(self, path: str, message: str, *, role: typing.Optional[str] = None):
        super().__init__(message, subject=path, role=role)
        self.path = path


class YamlText(str):
    """A value written as YAML text (a `--set` value): read exactly as the same text in
    a scenario file."""


def _join(path: str, key) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


def _line(mark) -> str:
    return f"line {mark.line + 1}" if mark is not None else "?"


# ---------------------------------------------------------------------------
# Reading a file of named entries: one pass of events, nodes only where needed.


class Document(typing.NamedTuple):
    names: list  # The entry names, in file order (names starting with "_" excluded).
    entry: typing.Optional[yaml.Node]  # The node of the entry asked for (None if absent).


def _resolve(resolver, kind, event):
    tag = event.tag
    if tag is None or tag == "!":
        value = event.value if kind is yaml.ScalarNode else None
        tag = resolver.resolve(kind, value, event.implicit)
    return tag


class _Frame:
    """An open mapping or sequence while composing."""

    __slots__ = ("node", "mapping", "keys", "expecting_key", "key", "key_node", "count", "building", "path", "root")

    def __init__(self, node, mapping, building, path, root=False):
        self.node = node  # The node being built, or None when only checking.
        self.mapping = mapping
        self.keys = {}  # Scalar key → its mark, for duplicate keys.
        self.expecting_key = True
        self.key = None  # The current key (None for an alias key).
        self.key_node = None
        self.count = 0  # Items so far (sequences).
        self.building = building
        self.path = path
        self.root = root


def _compose(text: str, want: typing.Optional[str], label: str, names_are: str = "scenario names") -> Document:
    """Parses `text`, a mapping of names to entries, with the event parser (one pass,
    no recursion); builds nodes for entry `want` and for anchored nodes only.  Raises
    ScenarioError(label or the path, ...).  `names_are` says what the top-level keys
    are, for the messages ("scenario names"; a sweep spec's are "fields")."""
    resolver = yaml.resolver.Resolver()
    loader = _Loader(text)
    names: list = []
    anchors: dict = {}
    found = [None]
    stack: list = []
    documents = 0
    root_seen = False

    def deliver(value) -> None:
        top = stack[-1]
        if top.mapping:
            if top.building:
                top.node.value.append((top.key_node, value))
            if top.root and top.key == want:
                found[0] = value
            top.expecting_key = True
        else:
            if top.building:
                top.node.value.append(value)
            top.count += 1

    try:
        while loader.check_event():
            event = loader.get_event()
            if isinstance(event, (yaml.StreamStartEvent, yaml.StreamEndEvent, yaml.DocumentEndEvent)):
                continue
            if isinstance(event, yaml.DocumentStartEvent):
                documents += 1
                if documents > 1:
                    raise ScenarioError(label, f"holds more than one YAML document ({_line(event.start_mark)})")
                continue
            if isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                frame = stack.pop()
                if frame.node is not None:
                    frame.node.end_mark = event.end_mark
                if stack:
                    deliver(frame.node)
                continue
            anchor = None if isinstance(event, yaml.AliasEvent) else event.anchor
            if not stack:  # The root.
                if not isinstance(event, yaml.MappingStartEvent):
                    raise ScenarioError(label, f"must be a mapping of {names_are}" + (" to scenarios" if names_are == "scenario names" else ""))
                root_seen = True
                stack.append(_Frame(None, True, False, "", root=True))
                continue
            top = stack[-1]
            if top.mapping and top.expecting_key:  # A key.
                if isinstance(event, yaml.ScalarEvent):
                    key = event.value
                    if key in top.keys:
                        what = names_are.rstrip("s") if top.root else "key"
                        raise ScenarioError(
                            label if top.root else _join(top.path, key),
                            f"duplicate {what} {key!r} ({_line(top.keys[key])} and {_line(event.start_mark)}): "
                            "the last one would silently win",
                        )
                    top.keys[key] = event.start_mark
                    if top.root:
                        names.append(key)
                    top.key = key
                    if top.building:
                        top.key_node = yaml.ScalarNode(
                            _resolve(resolver, yaml.ScalarNode, event), key, event.start_mark, event.end_mark, event.style
                        )
                elif isinstance(event, yaml.AliasEvent):
                    top.key, top.key_node = None, anchors.get(event.anchor)
                else:
                    raise ScenarioError(top.path or label, f"{_line(event.start_mark)}: a key must be plain text")
                top.expecting_key = False
                continue
            # A value: of the current key, or the next item of a sequence.
            if top.mapping:
                path = str(top.key) if top.root else _join(top.path, top.key if top.key is not None else "<<")
            else:
                path = _join(top.path, top.count)
            building = top.building or (top.root and want is not None and top.key == want) or anchor is not None
            if isinstance(event, yaml.AliasEvent):
                node = anchors.get(event.anchor)
                if node is None:
                    raise ScenarioError(path, f"{_line(event.start_mark)}: undefined alias *{event.anchor}")
                deliver(node)
                continue
            if isinstance(event, yaml.ScalarEvent):
                node = None
                if building:
                    node = yaml.ScalarNode(
                        _resolve(resolver, yaml.ScalarNode, event), event.value, event.start_mark, event.end_mark, event.style
                    )
                    if anchor is not None:
                        anchors[anchor] = node
                deliver(node)
                continue
            # A mapping or a sequence starts.
            if len(stack) > MAX_DEPTH:
                raise ScenarioError(path, f"nested deeper than {MAX_DEPTH} levels ({_line(event.start_mark)})")
            mapping = isinstance(event, yaml.MappingStartEvent)
            kind = yaml.MappingNode if mapping else yaml.SequenceNode
            node = None
            if building:
                node = kind(_resolve(resolver, kind, event), [], event.start_mark, None, event.flow_style)
                if anchor is not None:
                    anchors[anchor] = node
            stack.append(_Frame(node, mapping, building, path))
    except yaml.YAMLError as e:
        raise ScenarioError(label, f"not valid YAML: {' '.join(str(e).split())}") from None
    if not root_seen:
        raise ScenarioError(label, f"is empty: expected a mapping of {names_are}" + (" to scenarios" if names_are == "scenario names" else ""))
    return Document(names, found[0])


def check_structure(text: str, label: str, names_are: str) -> list:
    """The checks every YAML input takes, for a file that is not a scenario file (a
    sweep spec): one document, a mapping at the top, no duplicate key at any depth, at
    most MAX_DEPTH levels.  Returns the top-level keys; raises ScenarioError."""
    return _compose(text, None, label, names_are).names


def read_text(filename: typing.Union[str, Path], max_bytes: int = MAX_FILE_BYTES, what: str = "a scenario file") -> str:
    """The text of an input file: at most `max_bytes`, UTF-8, no NUL; raises
    ScenarioError naming the file."""
    path = Path(filename)
    label = str(path)
    try:
        size = path.stat().st_size
        if size > max_bytes:
            raise ScenarioError(label, f"is {size / 1e6:.1f} MB; {what} may be at most {max_bytes / 1e6:.0f} MB")
        data = path.read_bytes()
    except OSError as e:
        raise ScenarioError(label, f"cannot read: {e.strerror or e}") from None
    if len(data) > max_bytes:
        raise ScenarioError(label, f"{what} may be at most {max_bytes / 1e6:.0f} MB")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ScenarioError(label, f"not UTF-8 text (byte {e.start}): not {what}") from None
    if "\x00" in text:
        raise ScenarioError(label, f"holds a NUL character: not {what}")
    return text


def read_document(filename: typing.Union[str, Path], want: typing.Optional[str] = None, max_bytes: int = MAX_FILE_BYTES) -> Document:
    """The entry names of a file of named entries and the node of entry `want`."""
    return _compose(read_text(filename, max_bytes), want, str(Path(filename)))


def parse_text(text: str, label: str) -> yaml.Node:
    """One YAML value (a `--set` value) as a node, read as the file's values are
    (duplicate keys refused)."""
    if "\x00" in text:
        raise ScenarioError(label, "the value holds a NUL character")
    try:
        node = yaml.compose(text, Loader=_Loader)
    except yaml.YAMLError as e:
        raise ScenarioError(label, f"cannot read the value {text!r}: {' '.join(str(e).split())}") from None
    if node is None:
        return yaml.ScalarNode(_CORE + "null", "")
    pending = [(node, label, 0)]
    while pending:  # Duplicate keys, at any depth (iteratively: no recursion limit).
        n, where, depth = pending.pop()
        if depth > MAX_DEPTH:
            raise ScenarioError(where, f"nested deeper than {MAX_DEPTH} levels")
        if isinstance(n, yaml.MappingNode):
            seen = set()
            for k, v in n.value:
                if isinstance(k, yaml.ScalarNode) and k.tag != _CORE + "merge":
                    if k.value in seen:
                        raise ScenarioError(_join(where, k.value), "duplicate key: the last one would silently win")
                    seen.add(k.value)
                pending.append((v, _join(where, k.value if isinstance(k, yaml.ScalarNode) else "?"), depth + 1))
        elif isinstance(n, yaml.SequenceNode):
            pending.extend((v, _join(where, i), depth + 1) for i, v in enumerate(n.value))
    return node


# ---------------------------------------------------------------------------
# Schemas.


def fields_of(schema) -> typing.Optional[dict]:
    """{name: type} of a dataclass or a Drake struct, else None."""
    if dataclasses.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {f.name: hints.get(f.name, f.type) for f in dataclasses.fields(schema)}
    fields = getattr(schema, "__fields__", None)
    if isinstance(schema, type) and fields is not None and not isinstance(fields, dict):
        return {f.name: f.type for f in fields}
    return None


def _is_union(tp) -> bool:
    return typing.get_origin(tp) in (typing.Union, types.UnionType)


def _optional_of(tp):
    if _is_union(tp):
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is type(None):
            return args[0]
    return None


def type_name(tp) -> str:
    return _SIZED.sub("", getattr(tp, "__name__", str(tp)))


def _sized(tp) -> typing.Optional[int]:
    m = _SIZED.search(getattr(tp, "__name__", ""))
    return int(m.group(1)) if m else None


def _describe(tp) -> str:
    if tp is float or tp is int:
        return "a number"
    if tp is bool:
        return "true or false"
    if tp is str:
        return "text"
    if typing.get_origin(tp) in (list, typing.List) or tp is np.ndarray:
        return "a list"
    if fields_of(tp) is not None:
        return f"a mapping (the fields of {type_name(tp)})"
    return type_name(tp)


def _node_text(node) -> str:
    if isinstance(node, yaml.ScalarNode):
        return f"{node.value!r}" if node.value else "nothing (null)"
    if isinstance(node, yaml.SequenceNode):
        return "a list"
    return "a mapping"


_constructor = yaml.constructor.SafeConstructor()


def _scalar_value(node: yaml.ScalarNode):
    try:
        return _constructor.construct_object(node, deep=True)
    except (yaml.YAMLError, ValueError, TypeError, OverflowError):
        return node.value


MAX_SHOWN = 80  # Longest piece of an input value quoted in a message [characters].


def _clip(text: str) -> str:
    """`text` as a message shows it: at most MAX_SHOWN characters."""
    return text if len(text) <= MAX_SHOWN else f"{text[:MAX_SHOWN]}… ({len(text)} characters)"


def _check_scalar(node, tp, path: str) -> None:
    if not isinstance(node, yaml.ScalarNode):
        raise ScenarioError(path, f"expected {_describe(tp)}, got {_node_text(node)}")
    if node.tag not in _SCALAR_TAGS:
        raise ScenarioError(path, f"the tag {node.tag.replace(_CORE, '!!')} is not allowed here")
    value = _scalar_value(node)
    if tp in (float, int, bool) and node.style in ("'", '"'):
        # A quoted value is text in YAML: refused for a number or flag rather than coerced
        # (README "Scenario files"), in a file and in --set alike.
        what = "true or false" if tp is bool else "a number"
        raise ScenarioError(path, f"expected {what}, got the quoted text {_clip(node.value)!r}: write it without quotes")
    if tp is float or tp is int:
        if isinstance(value, bool) or value is None or not isinstance(value, (int, float, str)):
            raise ScenarioError(path, f"expected a number, got {_node_text(node)}")
        if isinstance(value, str):
            try:
                tp(value)
            except (ValueError, OverflowError):
                raise ScenarioError(path, f"expected a number, got {value!r}") from None
        elif tp is int and isinstance(value, float) and not value.is_integer():
            raise ScenarioError(path, f"expected a whole number, got {value!r}")
    elif tp is bool:
        if not (isinstance(value, bool) or value in ("true", "false")):
            raise ScenarioError(path, f"expected true or false, got {_node_text(node)}")
    elif tp is str or tp is Path:
        if not isinstance(value, str):
            raise ScenarioError(path, f"expected text, got {_node_text(node)}")


def _choose_variant(node, tp, path: str):
    """The member of Union `tp` that `node` selects (its tag, or the first member)."""
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    tag = node.tag if isinstance(node.tag, str) and node.tag.startswith("!") and not node.tag.startswith("!!") else None
    if tag is None:
        if isinstance(node, yaml.ScalarNode) and node.tag == _CORE + "null" and type(None) in typing.get_args(tp):
            return None
        return args[0]
    name = tag[1:]
    for a in args:
        if type_name(a) == name:
            if _RANDOM.match(name):
                raise ScenarioError(
                    path, f"!{name} is a random value: a scenario is deterministic (sweeps vary values, seeded)"
                )
            if fields_of(a) is not None and not dataclasses.is_dataclass(a) and name not in _DRAKE_VARIANTS:
                break
            return a
    choices = [f"!{type_name(a)}" for a in args if fields_of(a) is not None and (dataclasses.is_dataclass(a) or type_name(a) in _DRAKE_VARIANTS)]
    if _RANDOM.match(name):
        raise ScenarioError(path, f"!{name} is a random value: a scenario is deterministic (sweeps vary values, seeded)")
    raise ScenarioError(path, f"unknown tag !{name}" + (f"; one of {', '.join(choices)}" if choices else "; no tag is allowed here"))


def check_node(node, tp, path: str = "", _depth: int = 0, _count: typing.Optional[list] = None) -> None:
    """Checks `node` against the schema type `tp`; raises ScenarioError naming the path."""
    if _count is None:
        _count = [0]
    _count[0] += 1
    if _count[0] > MAX_ENTRY_NODES:
        raise ScenarioError(path, f"a scenario may hold at most {MAX_ENTRY_NODES} values")
    if _depth > MAX_DEPTH:
        raise ScenarioError(path, f"nested deeper than {MAX_DEPTH} levels")
    inner = _optional_of(tp)
    if inner is not None:
        if isinstance(node, yaml.ScalarNode) and node.tag == _CORE + "null":
            return
        tp = inner
    local_tag = isinstance(node.tag, str) and node.tag.startswith("!") and not node.tag.startswith("!!")
    if _is_union(tp):
        size = next((_sized(a) for a in typing.get_args(tp) if _sized(a)), None)
        chosen = _choose_variant(node, tp, path)
        if chosen is None:
            return
        if chosen is np.ndarray and size is not None:
            _check_vector(node, path, size)
            return
        if not local_tag and isinstance(node, yaml.MappingNode):
            fields = fields_of(chosen) or {}
            tagged = [a for a in typing.get_args(tp) if fields_of(a) and (dataclasses.is_dataclass(a) or type_name(a) in _DRAKE_VARIANTS)]
            unknown = [k.value for k, _ in node.value if isinstance(k, yaml.ScalarNode) and k.value not in fields]
            if unknown and len(tagged) > 1:
                owners = [f"!{type_name(a)}" for a in tagged if unknown[0] in fields_of(a)]
                raise ScenarioError(
                    _join(path, unknown[0]),
                    f"unknown field without a tag (it is !{type_name(chosen)} by default)"
                    + (f"; write {' or '.join(owners)} {{...}}" if owners else f"; one of {', '.join('!' + type_name(a) for a in tagged)}"),
                )
        node = _untagged(node) if local_tag else node
        check_node(node, chosen, path, _depth, _count)
        return
    if local_tag:
        raise ScenarioError(path, f"the tag {node.tag} is not allowed here (expected {_describe(tp)})")
    if isinstance(node.tag, str) and node.tag.startswith(_CORE) and node.tag not in _SCALAR_TAGS | _CONTAINER_TAGS:
        raise ScenarioError(path, f"the tag {node.tag.replace(_CORE, '!!')} is not allowed here")
    if isinstance(node.tag, str) and not node.tag.startswith(_CORE) and not local_tag:
        raise ScenarioError(path, f"the tag {node.tag} is not allowed here")
    fields = fields_of(tp)
    if fields is not None:
        if not isinstance(node, yaml.MappingNode):
            raise ScenarioError(path, f"expected {_describe(tp)}, got {_node_text(node)}")
        _flatten(node, path)
        for key_node, value_node in node.value:
            key = key_node.value
            sub = _join(path, key)
            if key not in fields:
                has = f"{type_name(tp)} has {', '.join(fields)}" if fields else f"{type_name(tp)} has no fields"
                raise ScenarioError(sub, f"unknown field; {has}")
            check_node(value_node, fields[key], sub, _depth + 1, _count)
        return
    origin = typing.get_origin(tp)
    if origin in (list, typing.List) or tp is np.ndarray:
        if not isinstance(node, yaml.SequenceNode):
            raise ScenarioError(path, f"expected a list, got {_node_text(node)}")
        (item,) = typing.get_args(tp) or (float,)
        for i, child in enumerate(node.value):
            check_node(child, item, _join(path, i), _depth + 1, _count)
        return
    if origin in (dict, typing.Dict, typing.Mapping) or (origin is not None and getattr(origin, "__name__", "") == "Mapping"):
        if not isinstance(node, yaml.MappingNode):
            raise ScenarioError(path, f"expected a mapping, got {_node_text(node)}")
        _flatten(node, path)
        _, item = typing.get_args(tp)
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                raise ScenarioError(path, "a key must be plain text")
            check_node(value_node, item, _join(path, key_node.value), _depth + 1, _count)
        return
    if tp in (float, int, bool, str, Path):
        _check_scalar(node, tp, path)
        return
    # Any other type: left to yaml_load_typed.


def _check_vector(node, path: str, size: int) -> None:
    if not isinstance(node, yaml.SequenceNode):
        raise ScenarioError(path, f"expected a list of {size} numbers, got {_node_text(node)}")
    if len(node.value) != size:
        raise ScenarioError(path, f"needs {size} numbers, got {len(node.value)}")
    for i, child in enumerate(node.value):
        _check_scalar(child, float, _join(path, i))


def _untagged(node):
    node = copy.copy(node)
    node.tag = _CORE + ("map" if isinstance(node, yaml.MappingNode) else "seq" if isinstance(node, yaml.SequenceNode) else "str")
    return node


def _flatten(node: yaml.MappingNode, path: str) -> None:
    """Refuses non-text and duplicate keys; resolves `<<` merge keys in place, as
    yaml_load_typed's loader would (the mapping's own keys win over merged ones)."""
    seen = {}
    merges = False
    for k, _ in node.value:
        if not isinstance(k, yaml.ScalarNode):
            raise ScenarioError(path, "a key must be plain text")
        if k.tag == _CORE + "merge":
            merges = True
            continue
        if k.value in seen:
            raise ScenarioError(
                _join(path, k.value),
                f"duplicate key ({_line(seen[k.value])} and {_line(k.start_mark)}): the last one would silently win",
            )
        seen[k.value] = k.start_mark
    if not merges:
        return
    try:
        _constructor.flatten_mapping(node)
    except yaml.YAMLError as e:
        raise ScenarioError(path, f"bad merge key: {' '.join(str(e).split())}") from None
    last = {k.value: i for i, (k, _) in enumerate(node.value)}
    node.value = [kv for i, kv in enumerate(node.value) if last[kv[0].value] == i]


# ---------------------------------------------------------------------------
# Loading and overriding.


def serialize(node) -> str:
    return yaml.serialize(node, Dumper=_Dumper)


def load_node(node, schema, path: str = "", defaults=None):
    """`node` checked against `schema` and loaded with yaml_load_typed over `defaults`
    (the schema's own by default).  Raises ScenarioError."""
    if node is None or (isinstance(node, yaml.ScalarNode) and node.tag == _CORE + "null"):
        node = yaml.MappingNode(_CORE + "map", [])
    check_node(node, schema, path)
    text = serialize(node)
    try:
        return yaml_load_typed(schema=schema, data=text, defaults=defaults if defaults is not None else schema())
    except (RuntimeError, ValueError, TypeError, AttributeError, KeyError, AssertionError, yaml.YAMLError) as e:
        message = " ".join(str(e).split()) or type(e).__name__
        raise ScenarioError(path, message[:300]) from None


_PATH = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*(\.[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*)*$")


def split_path(path: str) -> list:
    """'a.b[2].c' → ['a', 'b', 2, 'c']; raises ScenarioError for anything else."""
    if not isinstance(path, str) or not _PATH.match(path):
        raise ScenarioError(str(path), "not a field path (e.g. chaser.mass or chaser.inertia[2])")
    parts: list = []
    for piece in path.split("."):
        name, *indices = piece.split("[")
        parts.append(name)
        parts.extend(int(i.rstrip("]")) for i in indices)
    return parts


def _value_node(value, label: str):
    if isinstance(value, YamlText):
        return parse_text(str(value), label)
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, tuple):
        value = list(value)
    if value is None or isinstance(value, (bool, int, float, str, list, dict)):
        if isinstance(value, float) and not math.isfinite(value):
            text = ".nan" if math.isnan(value) else (".inf" if value > 0 else "-.inf")
            return yaml.ScalarNode(_CORE + "float", text)
        try:
            return yaml.SafeDumper(None).represent_data(value)
        except yaml.YAMLError as e:
            raise ScenarioError(label, f"cannot represent {value!r}: {e}") from None
    try:
        text = yaml_dump_typed(value)
    except Exception as e:  # A value of no known schema type.
        raise ScenarioError(label, f"cannot use a value of type {type(value).__name__}: {e}") from None
    return yaml.compose(text, Loader=_Loader) or yaml.MappingNode(_CORE + "map", [])


def _tag_variant(new, value, field_type) -> None:
    """A dataclass value put into a Union field is tagged with its type, as a file
    would write it (`initial: !WorldPoses {...}`)."""
    inner = _optional_of(field_type) or field_type
    if dataclasses.is_dataclass(value) and _is_union(inner) and isinstance(new, yaml.MappingNode):
        new.tag = f"!{type(value).__name__}"


def _merge(old, new):
    """`new` put where `old` was: a mapping merges into a mapping of the same tag."""
    if (
        isinstance(old, yaml.MappingNode)
        and isinstance(new, yaml.MappingNode)
        and (new.tag == old.tag or new.tag == _CORE + "map")
    ):
        merged = list(old.value)
        index = {k.value: i for i, (k, _) in enumerate(merged) if isinstance(k, yaml.ScalarNode)}
        for k, v in new.value:
            if isinstance(k, yaml.ScalarNode) and k.value in index:
                i = index[k.value]
                merged[i] = (merged[i][0], _merge(merged[i][1], v))
            else:
                merged.append((k, v))
        return yaml.MappingNode(old.tag, merged, old.start_mark, old.end_mark, old.flow_style)
    return new


def _field_type(tp, node, key, path: str):
    """The type of field `key` of the struct that `node` (of type `tp`) holds."""
    inner = _optional_of(tp)
    if inner is not None:
        tp = inner
    variant = _is_union(tp)
    if variant:
        tp = _choose_variant(node, tp, path)
    fields = fields_of(tp)
    if fields is None or not isinstance(node, yaml.MappingNode):
        raise ScenarioError(_join(path, key), f"no such field: {path or 'the scenario'} is {_describe(tp)}")
    if key not in fields:
        shown = f"!{type_name(tp)}" if variant else type_name(tp)
        raise ScenarioError(_join(path, key), f"no such field in {shown}; it has {', '.join(fields)}")
    return fields[key]


def set_path(obj, path: str, value, schema=None):
    """A copy of `obj` (loaded from `schema`, default its type) with the field at `path`
    ('a.b[2].c') set to `value` (a YamlText, or a Python value), checked and loaded
    through the same path as a file's values.  Raises ScenarioError."""
    return set_paths(obj, [(path, value)], schema)


def set_paths(obj, overrides, schema=None):
    """`set_path` for several (path, value) pairs, in order, with one dump and one load."""
    schema = schema or type(obj)
    overrides = list(overrides)
    if not overrides:
        return copy.deepcopy(obj)
    try:
        text = yaml_dump_typed(obj)
    except Exception as e:
        raise ScenarioError(overrides[0][0], f"cannot apply: the scenario does not dump: {e}") from None
    root = yaml.compose(text, Loader=_Loader) or yaml.MappingNode(_CORE + "map", [])
    for path, value in overrides:
        _put(root, schema, path, value)
    check_node(root, schema, "")
    try:  # Over a copy of `obj`: a field the dump leaves out (an unset Optional) keeps its value.
        return yaml_load_typed(schema=schema, data=serialize(root), defaults=copy.deepcopy(obj))
    except (RuntimeError, ValueError, TypeError, AttributeError, KeyError, AssertionError, yaml.YAMLError) as e:
        message = " ".join(str(e).split()) or type(e).__name__
        where = overrides[0][0] if len(overrides) == 1 else "override"
        raise ScenarioError(where, f"bad value: {message[:300]}", role="override") from None


def _put(root, schema, path: str, value) -> None:
    """Puts `value` at `path` in the node tree `root` of a dumped `schema` object."""
    parts = split_path(path)
    new = _value_node(value, path)
    tp, where = schema, ""
    node = root
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(part, int):
            if not isinstance(node, yaml.SequenceNode):
                raise ScenarioError(_join(where, part), f"no such index: {where} is not a list")
            if part >= len(node.value):
                raise ScenarioError(_join(where, part), f"index out of range: {where} has {len(node.value)} elements")
            inner = _optional_of(tp) or tp
            args = typing.get_args(inner)
            tp = args[0] if args and typing.get_origin(inner) in (list, typing.List) else float
            where = _join(where, part)
            if last:
                _tag_variant(new, value, tp)
                node.value[part] = _merge(node.value[part], new)
            else:
                node = node.value[part]
            continue
        tp_field = _field_type(tp, node, part, where)
        where = _join(where, part)
        if last:
            _tag_variant(new, value, tp_field)
        pair = next((kv for kv in node.value if isinstance(kv[0], yaml.ScalarNode) and kv[0].value == part), None)
        if pair is None:
            child = yaml.MappingNode(_CORE + "map", []) if not last else None
            node.value.append((yaml.ScalarNode(_CORE + "str", part), child if child is not None else new))
            pair = node.value[-1]
        if last:
            idx = node.value.index(pair)
            node.value[idx] = (pair[0], _merge(pair[1], new) if pair[1] is not new else new)
        else:
            node = pair[1]
        tp = tp_field
