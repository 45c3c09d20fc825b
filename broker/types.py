"""The interface type language: parsing type strings and checking values against them.

Grammar (whitespace is ignored)::

    type    := scalar | "list[" type "]" | "dict[str," type "]" | "optional[" type "]"
             | "ndarray[" dtype "," ndim "]" | StructName
    scalar  := bool | int64 | float64 | str | bytes | any | none
    dtype   := float64 | float32 | int64 | int32 | bool
    ndim    := 0 | 1 | 2 | ...

``to_wire`` turns a Python value into plain data for the wire (struct dataclasses become
dicts); ``from_wire`` checks plain data and builds the Python value back (dicts become
dataclasses). Both raise :class:`ArgumentTypeError` naming the path of the offending value.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from broker.errors import ArgumentTypeError

SCALARS = ("bool", "int64", "float64", "str", "bytes", "any", "none")
DTYPES = {"float64": np.float64, "float32": np.float32, "int64": np.int64, "int32": np.int32,
          "bool": np.bool_}
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1


@dataclass(frozen=True)
class TypeExpr:
    """A parsed type. kind: scalar | list | dict | optional | ndarray | struct."""

    kind: str
    name: str = ""              # scalar name, struct name or dtype name
    item: TypeExpr | None = None
    ndim: int = 0

    def __str__(self) -> str:
        if self.kind in ("scalar", "struct"):
            return self.name
        if self.kind == "ndarray":
            return f"ndarray[{self.name},{self.ndim}]"
        if self.kind == "dict":
            return f"dict[str,{self.item}]"
        return f"{self.kind}[{self.item}]"


class TypeSyntaxError(ValueError):
    """A type string is not in the grammar."""


def parse_type(text: str, structs: frozenset[str] | set[str] = frozenset()) -> TypeExpr:
    """Parse a type string; struct names must be in ``structs``."""
    s = text.replace(" ", "")
    return _parse(s, text, structs)


def _split_args(inner: str) -> list[str]:
    depth, start, parts = 0, 0, []
    for i, ch in enumerate(inner):
        if ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(inner[start:i])
            start = i + 1
    parts.append(inner[start:])
    return parts


def _parse(s: str, original: str, structs: frozenset[str] | set[str]) -> TypeExpr:
    if s in SCALARS:
        return TypeExpr("scalar", s)
    m = re.fullmatch(r"(list|dict|optional|ndarray)\[(.*)\]", s)
    if m:
        head, inner = m.group(1), m.group(2)
        parts = _split_args(inner)
        if head in ("list", "optional"):
            if len(parts) != 1 or not parts[0]:
                raise TypeSyntaxError(f"{original!r}: {head}[T] takes exactly one type")
            return TypeExpr(head, item=_parse(parts[0], original, structs))
        if head == "dict":
            if len(parts) != 2 or parts[0] != "str":
                raise TypeSyntaxError(f"{original!r}: dict keys must be str, as in dict[str,T]")
            return TypeExpr("dict", item=_parse(parts[1], original, structs))
        if len(parts) != 2 or parts[0] not in DTYPES or not parts[1].isdigit():
            raise TypeSyntaxError(f"{original!r}: expected ndarray[dtype,ndim] with dtype one of "
                                  f"{', '.join(DTYPES)} and ndim a whole number")
        return TypeExpr("ndarray", parts[0], ndim=int(parts[1]))
    if _IDENT.match(s) and s in structs:
        return TypeExpr("struct", s)
    allowed = ", ".join(SCALARS) + ", list[T], dict[str,T], optional[T], ndarray[dtype,ndim]"
    if structs:
        allowed += ", or a struct (" + ", ".join(sorted(structs)) + ")"
    raise TypeSyntaxError(f"unknown type {original!r}: expected {allowed}")


def struct_refs(t: TypeExpr) -> set[str]:
    """Struct names a type refers to."""
    if t.kind == "struct":
        return {t.name}
    return struct_refs(t.item) if t.item is not None else set()


def python_hint(t: TypeExpr) -> str:
    """The Python annotation for a type (used by codegen)."""
    if t.kind == "scalar":
        return {"bool": "bool", "int64": "int", "float64": "float", "str": "str",
                "bytes": "bytes", "any": "Any", "none": "None"}[t.name]
    if t.kind == "ndarray":
        return f"NDArray[np.{DTYPES[t.name].__name__}]"
    if t.kind == "struct":
        return t.name
    assert t.item is not None
    inner = python_hint(t.item)
    return {"list": f"list[{inner}]", "dict": f"dict[str, {inner}]",
            "optional": f"{inner} | None"}[t.kind]


@dataclass(frozen=True)
class StructInfo:
    """A struct's dataclass and its fields' types, in declaration order."""

    name: str
    cls: type
    fields: tuple[tuple[str, TypeExpr], ...]


def _describe(v: Any) -> str:
    if isinstance(v, np.ndarray):
        return f"ndarray(dtype={v.dtype}, shape={v.shape})"
    r = repr(v)
    return f"{type(v).__name__} {r[:40] + '...' if len(r) > 40 else r}"


def _fail(path: str, t: TypeExpr, v: Any, why: str = "") -> ArgumentTypeError:
    return ArgumentTypeError(f"{path}: expected {t}, got {_describe(v)}{'; ' + why if why else ''}")


def _check_array(t: TypeExpr, v: Any, path: str) -> np.ndarray:
    want = np.dtype(DTYPES[t.name])
    if isinstance(v, np.ndarray):
        a = v
    elif isinstance(v, (list, tuple)):
        try:
            a = np.asarray(v)
        except ValueError as e:
            raise _fail(path, t, v, "not a rectangular array") from e
        if a.size == 0:
            a = a.astype(want)
    else:
        raise _fail(path, t, v)
    if a.ndim != t.ndim:
        raise _fail(path, t, v, f"ndim {a.ndim} != {t.ndim}")
    if a.dtype != want:
        if a.dtype == object or not np.can_cast(a.dtype, want, "safe"):
            raise _fail(path, t, v, f"dtype {a.dtype} does not convert safely to {want}")
        a = a.astype(want)
    return a


def _check_scalar(t: TypeExpr, v: Any, path: str) -> Any:
    n = t.name
    if n == "any":
        return v
    if n == "none":
        if v is not None:
            raise _fail(path, t, v)
        return None
    if n == "bool":
        if isinstance(v, (bool, np.bool_)):
            return bool(v)
        raise _fail(path, t, v)
    if n == "int64":
        if isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)):
            iv = int(v)
            if not _INT64_MIN <= iv <= _INT64_MAX:
                raise _fail(path, t, v, "outside the int64 range")
            return iv
        raise _fail(path, t, v)
    if n == "float64":
        if isinstance(v, (float, int, np.floating, np.integer)) and not isinstance(
                v, (bool, np.bool_)):
            return float(v)
        raise _fail(path, t, v)
    if n == "str":
        if isinstance(v, str):
            return v
        raise _fail(path, t, v)
    if isinstance(v, (bytes, bytearray, memoryview)):
        return bytes(v)
    raise _fail(path, t, v)


def convert(t: TypeExpr, v: Any, path: str, structs: Mapping[str, StructInfo],
            to_wire: bool) -> Any:
    """Check ``v`` against ``t``; struct values become dicts (to_wire) or dataclasses."""
    k = t.kind
    if k == "scalar":
        return _check_scalar(t, v, path)
    if k == "ndarray":
        return _check_array(t, v, path)
    if k == "optional":
        assert t.item is not None
        return None if v is None else convert(t.item, v, path, structs, to_wire)
    if k == "list":
        assert t.item is not None
        if not isinstance(v, (list, tuple)):
            raise _fail(path, t, v)
        return [convert(t.item, x, f"{path}[{i}]", structs, to_wire) for i, x in enumerate(v)]
    if k == "dict":
        assert t.item is not None
        if not isinstance(v, Mapping):
            raise _fail(path, t, v)
        out = {}
        for key, x in v.items():
            if not isinstance(key, str):
                raise _fail(f"{path} key", TypeExpr("scalar", "str"), key)
            out[key] = convert(t.item, x, f"{path}[{key!r}]", structs, to_wire)
        return out
    info = structs[t.name]
    if to_wire:
        if not isinstance(v, info.cls):
            raise _fail(path, t, v)
        return {f: convert(ft, getattr(v, f), f"{path}.{f}", structs, True)
                for f, ft in info.fields}
    if isinstance(v, info.cls):                 # library transport: already built
        return v
    if not isinstance(v, Mapping):
        raise _fail(path, t, v)
    names = [f for f, _ in info.fields]
    missing = [f for f in names if f not in v]
    extra = [f for f in v if f not in names]
    if missing or extra:
        raise ArgumentTypeError(f"{path}: struct {t.name} fields do not match: "
                                f"missing {missing}, unexpected {extra}")
    return info.cls(**{f: convert(ft, v[f], f"{path}.{f}", structs, False)
                       for f, ft in info.fields})


Converter = Callable[[Any, str], Any]


def compile_converter(t: TypeExpr, structs: Mapping[str, StructInfo], to_wire: bool) -> Converter:
    """A function ``f(value, path)`` equal to ``convert(t, value, path, structs, to_wire)``.

    It accepts the values that need no conversion (an array of the declared dtype and ndim,
    a Python float for float64, a struct built by the caller, ...) without walking the type
    and without building path strings; anything else goes to :func:`convert`, which converts
    it or raises the error naming the path. Built once per method (``Interface.plan``).
    """
    def generic(v: Any, path: str) -> Any:
        return convert(t, v, path, structs, to_wire)

    k = t.kind
    if k == "scalar":
        fast_type = _FAST_SCALARS.get(t.name)
        if t.name == "any":
            return lambda v, path: v
        if t.name == "none":
            return lambda v, path: None if v is None else generic(v, path)
        if t.name == "int64":
            return lambda v, path: v if type(v) is int and _INT64_MIN <= v <= _INT64_MAX \
                else generic(v, path)
        return lambda v, path: v if type(v) is fast_type else generic(v, path)
    if k == "ndarray":
        want, ndim = np.dtype(DTYPES[t.name]), t.ndim

        def array(v: Any, path: str) -> Any:
            if type(v) is np.ndarray and v.ndim == ndim and (v.dtype is want or v.dtype == want):
                return v
            return generic(v, path)
        return array
    assert k == "struct" or t.item is not None
    if k == "optional":
        inner = compile_converter(t.item, structs, to_wire)  # type: ignore[arg-type]
        return lambda v, path: None if v is None else inner(v, path)
    if k == "list":
        item = compile_converter(t.item, structs, to_wire)  # type: ignore[arg-type]

        def seq(v: Any, path: str) -> Any:
            if type(v) is list or type(v) is tuple:
                try:
                    return [item(x, "") for x in v]
                except ArgumentTypeError:
                    pass                                  # again, for the error's path
            return generic(v, path)
        return seq
    if k == "dict":
        item = compile_converter(t.item, structs, to_wire)  # type: ignore[arg-type]

        def mapping(v: Any, path: str) -> Any:
            if type(v) is dict:
                try:
                    out = {}
                    for key, x in v.items():
                        if type(key) is not str:
                            break
                        out[key] = item(x, "")
                    else:
                        return out
                except ArgumentTypeError:
                    pass                                  # again, for the error's path
            return generic(v, path)
        return mapping
    info = structs[t.name]
    cls, names = info.cls, tuple(f for f, _ in info.fields)
    convs = tuple(compile_converter(ft, structs, to_wire) for _, ft in info.fields)
    pairs = tuple(zip(names, convs, strict=True))
    if to_wire:
        def struct_out(v: Any, path: str) -> Any:
            if type(v) is cls:
                try:
                    return {f: c(getattr(v, f), "") for f, c in pairs}
                except ArgumentTypeError:
                    pass
            return generic(v, path)
        return struct_out

    def struct_in(v: Any, path: str) -> Any:
        if type(v) is dict and len(v) == len(names):
            try:
                return cls(**{f: c(v[f], "") for f, c in pairs})
            except (ArgumentTypeError, KeyError):
                pass
        return generic(v, path)
    return struct_in


_FAST_SCALARS: dict[str, type] = {"bool": bool, "float64": float, "str": str, "bytes": bytes}
