"""A compiled validator for the JSON Schema (draft-07) subset of rotref's schema files, linear in the document.

The oracle's checker validates every vector file against its own packaged schema
(``data/vectors.schema.json``) and every results file against ``data/results.schema.json``. The general
validator (:mod:`jsonschema`) re-walks the schema for every node and spends 1.7 s on the 0.3 MB vector
file (503 s on 45 MB); here the schema is compiled once into nested closures, one per schema node, so
that validating costs one closure call per (document node, applicable schema node) and nothing else.

The verdicts are those of :class:`jsonschema.Draft7Validator` (``tests/test_check_fuzz.py`` compares
them on mutated files): ``integer`` admits a float with no fractional part, ``true`` and ``false`` are
not numbers and never equal 1 or 0, ``pattern`` is searched (not anchored), ``format`` is an annotation.
A keyword outside the subset is refused when the schema is compiled, so a constraint is never skipped
silently. Only local references (``#``, ``#/definitions/NAME``) are resolved: a schema never reaches a
file or the network.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["Invalid", "Validator", "compile_schema", "ANNOTATIONS"]

Message = Callable[[], str]
Check = Callable[[Any], "tuple[tuple, Message] | None"]
"""A compiled schema node: None when the instance is valid, else (path inside the instance, message);
the message is made only when asked for (a failing ``if`` or ``oneOf`` branch costs no text)."""

ANNOTATIONS = frozenset({"$schema", "$id", "$comment", "title", "description", "default", "examples",
                         "format", "readOnly", "writeOnly", "definitions"})
"""Keywords that do not constrain (``definitions`` is reached through ``$ref``); ``x-`` keywords too."""


class Invalid(ValueError):
    """The instance breaks the schema at ``path`` (a tuple of keys and indices)."""

    def __init__(self, path: tuple, message: str) -> None:
        super().__init__(message)
        self.path = path
        self.message = message


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _is_integer(x: Any) -> bool:
    if isinstance(x, bool):
        return False
    return isinstance(x, int) or (isinstance(x, float) and math.isfinite(x) and x.is_integer())


_TYPES: dict[str, Callable[[Any], bool]] = {
    "object": lambda x: isinstance(x, dict),
    "array": lambda x: isinstance(x, list),
    "string": lambda x: isinstance(x, str),
    "number": _is_number,
    "integer": _is_integer,
    "boolean": lambda x: isinstance(x, bool),
    "null": lambda x: x is None,
}


def _equal(a: Any, b: Any) -> bool:
    """JSON equality: a boolean equals only a boolean; 1 and 1.0 are equal; containers element-wise."""
    if isinstance(a, bool) or isinstance(b, bool):
        return isinstance(a, bool) and isinstance(b, bool) and a == b
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, (dict, list)) or isinstance(b, (dict, list)):
        return False
    if _is_number(a) != _is_number(b):
        return False
    return bool(a == b)


def _show(x: Any) -> str:
    text = repr(x)
    return text if len(text) <= 60 else text[:57] + "..."


class Validator:
    """A schema compiled once; :meth:`validate` raises :class:`Invalid`, :meth:`error` returns it or None."""

    def __init__(self, schema: Mapping[str, Any]) -> None:
        self._root = schema
        self._refs: dict[str, Check] = {}
        self._check = self._compile(schema)

    def error(self, instance: Any) -> Invalid | None:
        """The first place where ``instance`` breaks the schema, or None when it is valid."""
        found = self._check(instance)
        return None if found is None else Invalid(found[0], found[1]())

    def validate(self, instance: Any) -> None:
        """Raise :class:`Invalid` (a ValueError) naming the first place ``instance`` breaks the schema."""
        found = self._check(instance)
        if found is not None:
            raise Invalid(found[0], found[1]())

    def is_valid(self, instance: Any) -> bool:
        """Whether ``instance`` is valid."""
        return self._check(instance) is None

    # -- compiling ---------------------------------------------------------------------------------

    def _ref(self, ref: str) -> Check:
        if ref in self._refs:
            return self._refs[ref]
        if ref == "#":
            target: Any = self._root
        elif ref.startswith("#/"):
            target = self._root
            for part in ref[2:].split("/"):
                part = part.replace("~1", "/").replace("~0", "~")
                if not isinstance(target, dict) or part not in target:
                    raise ValueError(f"schema: unresolvable $ref {ref!r}")
                target = target[part]
        else:
            raise ValueError(f"schema: only local $ref ('#/definitions/...') is followed, got {ref!r}")
        cell: list[Check] = []
        self._refs[ref] = lambda x: cell[0](x)  # a recursive reference resolves through the cell
        cell.append(self._compile(target))
        self._refs[ref] = cell[0]
        return cell[0]

    def _compile(self, node: Any) -> Check:
        if node is True or node == {}:
            return lambda x: None
        if node is False:
            return lambda x: ((), lambda: "nothing is allowed here")
        if not isinstance(node, dict):
            raise ValueError(f"schema: a schema must be an object or a boolean, got {_show(node)}")
        unknown = [k for k in node if k not in _KEYWORDS and k not in ANNOTATIONS and not k.startswith("x-")]
        if unknown:
            raise ValueError(f"schema: keyword {unknown[0]!r} is not supported by rotref._jsonschema")
        if "$ref" in node:  # draft-07: siblings of $ref are ignored
            return self._ref(node["$ref"])
        checks: list[Check] = []
        for key in _ORDER:
            if key in node:
                made = _KEYWORDS[key](self, node[key], node)
                if made is not None:
                    checks.append(made)
        if not checks:
            return lambda x: None
        if len(checks) == 1:
            return checks[0]
        chain = tuple(checks)

        def all_of(x: Any) -> tuple[tuple, Message] | None:
            for c in chain:
                e = c(x)
                if e is not None:
                    return e
            return None
        return all_of


def _type(v: Validator, value: Any, node: dict) -> Check:
    names = [value] if isinstance(value, str) else list(value)
    tests = tuple(_TYPES[n] for n in names)
    if len(tests) == 1:
        test = tests[0]
        return lambda x: None if test(x) else ((), lambda: f"{_show(x)} is not of type {names[0]!r}")
    return lambda x: None if any(t(x) for t in tests) else ((), lambda: f"{_show(x)} is not of type {' or '.join(names)}")


def _enum(v: Validator, value: Any, node: dict) -> Check:
    options = list(value)
    strings = frozenset(o for o in options if isinstance(o, str))
    others = [o for o in options if not isinstance(o, str)]
    text = f"is not one of {', '.join(map(repr, options[:8]))}{', ...' if len(options) > 8 else ''}"

    def check(x: Any) -> tuple[tuple, Message] | None:
        if isinstance(x, str):
            return None if x in strings else ((), lambda: f"{_show(x)} {text}")
        return None if any(_equal(x, o) for o in others) else ((), lambda: f"{_show(x)} {text}")
    return check


def _const(v: Validator, value: Any, node: dict) -> Check:
    if isinstance(value, str):
        return lambda x: None if isinstance(x, str) and x == value else ((), lambda: f"{_show(x)} is not {value!r}")
    return lambda x: None if _equal(x, value) else ((), lambda: f"{_show(x)} is not {value!r}")


def _pattern(v: Validator, value: Any, node: dict) -> Check:
    rx = re.compile(value)
    return lambda x: None if not isinstance(x, str) or rx.search(x) else ((), lambda: f"{_show(x)} does not match {value!r}")


def _bound(test: Callable[[Any, Any], bool], words: str, kind: Callable[[Any], bool]) -> Callable[..., Check]:
    def make(v: Validator, value: Any, node: dict) -> Check:
        return lambda x: None if not kind(x) or test(x, value) else ((), lambda: f"{_show(x)} {words} {value!r}")
    return make


def _str(x: Any) -> bool:
    return isinstance(x, str)


def _list(x: Any) -> bool:
    return isinstance(x, list)


def _obj(x: Any) -> bool:
    return isinstance(x, dict)


def _min_length(v: Validator, value: Any, node: dict) -> Check:
    return lambda x: None if not _str(x) or len(x) >= value else ((), lambda: f"{_show(x)} is shorter than {value}")


def _max_length(v: Validator, value: Any, node: dict) -> Check:
    return lambda x: None if not _str(x) or len(x) <= value else ((), lambda: f"{_show(x)} is longer than {value}")


def _min_items(v: Validator, value: Any, node: dict) -> Check:
    return lambda x: None if not _list(x) or len(x) >= value else ((), lambda: f"{_show(x)} has fewer than {value} items")


def _max_items(v: Validator, value: Any, node: dict) -> Check:
    return lambda x: None if not _list(x) or len(x) <= value else ((), lambda: f"{_show(x)} has more than {value} items")


def _min_properties(v: Validator, value: Any, node: dict) -> Check:
    return lambda x: None if not _obj(x) or len(x) >= value else ((), lambda: f"{_show(x)} has fewer than {value} properties")


def _max_properties(v: Validator, value: Any, node: dict) -> Check:
    return lambda x: None if not _obj(x) or len(x) <= value else ((), lambda: f"{_show(x)} has more than {value} properties")


def _required(v: Validator, value: Any, node: dict) -> Check:
    names = tuple(value)

    def check(x: Any) -> tuple[tuple, Message] | None:
        if isinstance(x, dict):
            for name in names:
                if name not in x:
                    return (), lambda: f"{name!r} is a required property"
        return None
    return check


def _properties(v: Validator, value: Any, node: dict) -> Check:
    """``properties``, ``patternProperties`` and ``additionalProperties`` of one node, as one check."""
    props = {k: v._compile(s) for k, s in value.items()}
    patterns = [(re.compile(p), v._compile(s)) for p, s in node.get("patternProperties", {}).items()]
    extra_schema = node.get("additionalProperties", True)
    extra = None if extra_schema is True else v._compile(extra_schema)
    closed = extra_schema is False

    if extra is None and not patterns:  # only the named properties constrain: look them up
        named = tuple(props.items())

        def check_named(x: Any) -> tuple[tuple, Message] | None:
            if not isinstance(x, dict):
                return None
            for key, c in named:
                if key in x:
                    e = c(x[key])
                    if e is not None:
                        return (key,) + e[0], e[1]
            return None
        return check_named

    def check(x: Any) -> tuple[tuple, Message] | None:
        if not isinstance(x, dict):
            return None
        for key, item in x.items():
            c = props.get(key)
            matched = c is not None
            if c is not None:
                e = c(item)
                if e is not None:
                    return (key,) + e[0], e[1]
            for rx, pc in patterns:
                if rx.search(key):
                    matched = True
                    e = pc(item)
                    if e is not None:
                        return (key,) + e[0], e[1]
            if not matched and extra is not None:
                if closed:
                    return (), lambda: f"additional property {key!r} is not allowed"
                e = extra(item)
                if e is not None:
                    return (key,) + e[0], e[1]
        return None
    return check


def _pattern_properties(v: Validator, value: Any, node: dict) -> Check | None:
    return None if "properties" in node else _properties(v, {}, node)


def _additional_properties(v: Validator, value: Any, node: dict) -> Check | None:
    return None if "properties" in node or "patternProperties" in node else _properties(v, {}, node)


def _property_names(v: Validator, value: Any, node: dict) -> Check:
    c = v._compile(value)

    def check(x: Any) -> tuple[tuple, Message] | None:
        if isinstance(x, dict):
            for key in x:
                e = c(key)
                if e is not None:
                    return (key,), lambda: f"property name {e[1]()}"
        return None
    return check


def _items(v: Validator, value: Any, node: dict) -> Check:
    if isinstance(value, list):
        each = [v._compile(s) for s in value]
        extra_schema = node.get("additionalItems", True)
        extra = None if extra_schema is True else v._compile(extra_schema)

        def tuple_check(x: Any) -> tuple[tuple, Message] | None:
            if not isinstance(x, list):
                return None
            for j, item in enumerate(x):
                c = each[j] if j < len(each) else extra
                if c is not None:
                    e = c(item)
                    if e is not None:
                        return (j,) + e[0], e[1]
            return None
        return tuple_check
    c = v._compile(value)

    def check(x: Any) -> tuple[tuple, Message] | None:
        if isinstance(x, list):
            for j, item in enumerate(x):
                e = c(item)
                if e is not None:
                    return (j,) + e[0], e[1]
        return None
    return check


def _additional_items(v: Validator, value: Any, node: dict) -> None:
    return None  # handled with a list-valued 'items'; without one it constrains nothing


def _contains(v: Validator, value: Any, node: dict) -> Check:
    c = v._compile(value)
    return lambda x: None if not _list(x) or any(c(i) is None for i in x) else \
        ((), lambda: f"{_show(x)} contains no valid item")


def _unique_items(v: Validator, value: Any, node: dict) -> Check | None:
    if not value:
        return None

    def check(x: Any) -> tuple[tuple, Message] | None:
        if not isinstance(x, list):
            return None
        if all(isinstance(i, str) for i in x):
            if len(set(x)) == len(x):
                return None
        else:
            for j in range(len(x)):
                for k in range(j):
                    if _equal(x[j], x[k]):
                        return (), lambda: f"{_show(x)} has non-unique elements"
            return None
        return (), lambda: f"{_show(x)} has non-unique elements"
    return check


def _all_of(v: Validator, value: Any, node: dict) -> Check:
    checks = tuple(v._compile(s) for s in value)

    def check(x: Any) -> tuple[tuple, Message] | None:
        for c in checks:
            e = c(x)
            if e is not None:
                return e
        return None
    return check


def _deepest(errors: list[tuple[tuple, Message]], x: Any, word: str) -> tuple[tuple, Message]:
    """The error that went deepest into the instance (the branch that matched longest), as best_match."""
    if not errors:
        return (), lambda: f"{_show(x)} is valid under none of the {word} schemas"
    return max(errors, key=lambda e: len(e[0]))


def _any_of(v: Validator, value: Any, node: dict) -> Check:
    checks = tuple(v._compile(s) for s in value)

    def check(x: Any) -> tuple[tuple, Message] | None:
        errors = []
        for c in checks:
            e = c(x)
            if e is None:
                return None
            errors.append(e)
        return _deepest(errors, x, "anyOf")
    return check


def _one_of(v: Validator, value: Any, node: dict) -> Check:
    checks = tuple(v._compile(s) for s in value)

    def check(x: Any) -> tuple[tuple, Message] | None:
        valid, errors = 0, []
        for c in checks:
            e = c(x)
            if e is None:
                valid += 1
            else:
                errors.append(e)
        if valid == 1:
            return None
        if valid == 0:
            return _deepest(errors, x, "oneOf")
        return (), lambda: f"{_show(x)} is valid under more than one of the oneOf schemas"
    return check


def _not(v: Validator, value: Any, node: dict) -> Check:
    c = v._compile(value)
    return lambda x: ((), lambda: f"{_show(x)} must not be valid under {_show(value)}") if c(x) is None else None


def _if(v: Validator, value: Any, node: dict) -> Check | None:
    cond = v._compile(value)
    then = v._compile(node["then"]) if "then" in node else None
    other = v._compile(node["else"]) if "else" in node else None
    if then is None and other is None:
        return None

    def check(x: Any) -> tuple[tuple, Message] | None:
        branch = then if cond(x) is None else other
        return None if branch is None else branch(x)
    return check


def _ignored(v: Validator, value: Any, node: dict) -> None:
    return None  # read by the keyword it belongs to ('then'/'else' by 'if')


def _multiple_of(v: Validator, value: Any, node: dict) -> Check:
    def check(x: Any) -> tuple[tuple, Message] | None:
        if not _is_number(x):
            return None
        if isinstance(value, float) or isinstance(x, float):
            q = x / value
            ok = math.isfinite(q) and q == int(q)
        else:
            ok = x % value == 0
        return None if ok else ((), lambda: f"{_show(x)} is not a multiple of {value!r}")
    return check


_KEYWORDS: dict[str, Callable[..., Check | None]] = {
    "type": _type, "enum": _enum, "const": _const, "pattern": _pattern,
    "minLength": _min_length, "maxLength": _max_length, "minItems": _min_items, "maxItems": _max_items,
    "minProperties": _min_properties, "maxProperties": _max_properties,
    "minimum": _bound(lambda x, b: x >= b, "is less than", _is_number),
    "maximum": _bound(lambda x, b: x <= b, "is greater than", _is_number),
    "exclusiveMinimum": _bound(lambda x, b: x > b, "is not greater than", _is_number),
    "exclusiveMaximum": _bound(lambda x, b: x < b, "is not less than", _is_number),
    "multipleOf": _multiple_of,
    "required": _required, "properties": _properties, "patternProperties": _pattern_properties,
    "additionalProperties": _additional_properties, "propertyNames": _property_names,
    "items": _items, "additionalItems": _additional_items, "contains": _contains, "uniqueItems": _unique_items,
    "allOf": _all_of, "anyOf": _any_of, "oneOf": _one_of, "not": _not,
    "if": _if, "then": _ignored, "else": _ignored, "$ref": _ignored,
}
_ORDER = tuple(_KEYWORDS)  # the type first: a message names the wrong type before a wrong detail


def compile_schema(schema: Mapping[str, Any]) -> Validator:
    """The :class:`Validator` of ``schema`` (a ValueError names a keyword outside the supported subset)."""
    return Validator(schema)
