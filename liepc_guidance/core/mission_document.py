"""Mission documents as text: decoding under resource limits, YAML 1.2.

:func:`load_document` turns the bytes or text of a mission document (YAML or JSON) into
a mapping, enforcing :class:`Limits` on size, nesting depth and value count, because the
mission topic accepts whatever any participant on the domain publishes; YAML is read with
the 1.2 core schema (:class:`Yaml12Loader`). Every problem raises :class:`MissionError`.
What the mapping must hold (legs, fields, geofence) is :mod:`liepc_guidance.core.mission`'s.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any

import yaml


class MissionError(ValueError):
    """A mission document is invalid; the message says where and why."""


@dataclass(frozen=True)
class Limits:
    """Resource limits for mission documents (hostile-input protection)."""

    max_bytes: int = 256 * 1024
    max_depth: int = 8
    max_legs: int = 100
    max_waypoints: int = 1000
    # Values (mappings, lists, scalars) in the decoded document: YAML aliases let a few
    # hundred bytes expand into millions of values ("billion laughs").
    max_nodes: int = 100_000
    # Largest |coordinate|, altitude, radius or length, m (10 000 km): far beyond any
    # mission, and far below where squared distances overflow (1e308 m made the loiter
    # entry fail and the distances infinite).
    max_extent: float = 1e7


def check_shape(obj: Any, limits: Limits) -> None:
    """Raise MissionError if ``obj`` nests deeper than max_depth or holds over max_nodes values.

    Iterative with a budget, so that aliased (shared or cyclic) YAML structures cost at
    most ``max_nodes`` visits.
    """
    stack, nodes = [(obj, 0)], 0
    while stack:
        item, level = stack.pop()
        nodes += 1
        if nodes > limits.max_nodes:
            raise MissionError(f"document holds more than {limits.max_nodes} values")
        children = item.values() if isinstance(item, dict) else item if isinstance(item, list) \
            else None
        if children is None:
            continue
        if level + 1 > limits.max_depth:
            raise MissionError(f"document is nested deeper than {limits.max_depth} levels")
        stack.extend((child, level + 1) for child in children)


def load_document(text: str | bytes, limits: Limits = Limits()) -> dict:
    """Decode a YAML or JSON mission document into a dict, enforcing ``limits``."""
    if isinstance(text, bytes):
        if len(text) > limits.max_bytes:
            raise MissionError(f"document is {len(text)} bytes, limit {limits.max_bytes}")
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise MissionError(f"document is not valid UTF-8: {exc}") from None
    try:
        size = len(text.encode("utf-8"))
    except UnicodeEncodeError as exc:
        raise MissionError(f"document is not encodable as UTF-8: {exc}") from None
    if size > limits.max_bytes:
        raise MissionError(f"document is larger than {limits.max_bytes} bytes")
    if not text.strip():
        raise MissionError("document is empty")
    doc = _decode(text)
    if not isinstance(doc, dict):
        raise MissionError(f"document must be a mapping with 'legs', got {type(doc).__name__}")
    check_shape(doc, limits)
    return doc


# The decoders raise more than their own errors on hostile text: ValueError for an
# invalid date or an integer beyond Python's digit limit, RecursionError for deep nesting,
# even AttributeError (PyYAML 6 on an empty '!!timestamp'). Any of them means "not a
# document we can read", so all are caught here, and only here.
_DECODE_ERRORS = (Exception,)


class Yaml12Loader(yaml.SafeLoader):
    """PyYAML's safe loader with the YAML 1.2 core schema's implicit types only.

    PyYAML implements YAML 1.1, where ``12:30:45`` is the sexagesimal integer 45045,
    ``1_000`` is 1000, ``yes``/``no``/``on``/``off`` are booleans and ``2001-01-01`` a
    date. Here those stay strings (so a number field holding one is rejected by name);
    only ``true``/``false``, ``null``/``~``, decimal/0o/0x integers and decimal floats
    with ``.inf``/``.nan`` are typed, as in the YAML 1.2 core schema. No merge keys.
    """

    yaml_implicit_resolvers: dict = {}


for _tag, _pattern, _first in (
        ("bool", r"^(?:true|True|TRUE|false|False|FALSE)$", "tTfF"),
        ("null", r"^(?:~|null|Null|NULL|)$", ["~", "n", "N", ""]),
        ("int", r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$", "-+0123456789"),
        ("float", r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
                  r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$", "-+0123456789.")):
    Yaml12Loader.add_implicit_resolver(f"tag:yaml.org,2002:{_tag}", re.compile(_pattern),
                                       list(_first))


def _construct_int12(loader: yaml.SafeLoader, node: yaml.Node) -> int:
    value = loader.construct_scalar(node)
    if value.startswith("0o"):
        return int(value[2:], 8)
    return int(value, 16) if value.startswith("0x") else int(value, 10)


def _construct_bool12(loader: yaml.SafeLoader, node: yaml.Node) -> bool:
    return loader.construct_scalar(node).lower() == "true"


Yaml12Loader.add_constructor("tag:yaml.org,2002:int", _construct_int12)
Yaml12Loader.add_constructor("tag:yaml.org,2002:bool", _construct_bool12)


def load_yaml12(text: str) -> Any:
    """Decode YAML text with the 1.2 core schema (:class:`Yaml12Loader`)."""
    return yaml.load(text, Loader=Yaml12Loader)  # a SafeLoader subclass: no object tags


def _decode(text: str) -> Any:
    """JSON if it parses as JSON, else YAML (a flow mapping '{a: 1}' is YAML, not bad JSON)."""
    if text.lstrip().startswith("{"):
        try:
            return json.loads(text)
        except _DECODE_ERRORS:
            pass
    try:
        return load_yaml12(text)
    except _DECODE_ERRORS as exc:
        raise MissionError(f"document is neither valid YAML nor JSON: {exc}") from None
