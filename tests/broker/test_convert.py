"""The compiled converters (Interface.plans) agree with the generic type walk.

The RPC path uses converters compiled once per method, with fast paths for values that
need no conversion; the oracle is :func:`broker.types.convert`, which walks the type. For
any value, valid or not, both must give the same result or the same error message.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from broker.errors import ArgumentTypeError
from broker.types import compile_converter, convert
from tests.broker.iface.echo import Bundle, EchoClient, Inner

IFACE = EchoClient.INTERFACE
TYPES = {name: t for name, t in IFACE.structs["Bundle"].fields}


def _norm(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return ("nd", v.dtype.str, v.shape, v.tobytes())
    if isinstance(v, (Bundle, Inner)):
        return (type(v).__name__, *(_norm(getattr(v, f)) for f in v.__dataclass_fields__))
    if isinstance(v, dict):
        return {k: _norm(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_norm(x) for x in v]
    return (type(v).__name__, v)


def _outcome(f, v: Any) -> Any:
    try:
        return "ok", _norm(f(v))
    except ArgumentTypeError as e:
        return "error", str(e)


scalars = st.one_of(st.none(), st.booleans(), st.integers(-2**64, 2**64),
                    st.floats(allow_nan=False), st.text(max_size=3), st.binary(max_size=3),
                    st.integers(-5, 5).map(np.int32), st.floats(-1, 1).map(np.float32),
                    st.just(np.bool_(True)))
arrays = st.one_of(
    st.sampled_from(["<f8", "<f4", "<i8", "<i4", "|b1", "<c16"]).flatmap(
        lambda dt: st.integers(0, 3).flatmap(
            lambda nd: st.just(np.zeros((2,) * nd, dtype=dt)))),
    st.lists(st.floats(-1, 1), max_size=3))
leaves = st.one_of(scalars, arrays)
values = st.recursive(leaves, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(st.one_of(st.text(max_size=2), st.integers()),
                                                 inner, max_size=3)), max_leaves=6)


@settings(max_examples=300, deadline=None)
@given(field=st.sampled_from(sorted(TYPES)), value=values, to_wire=st.booleans())
def test_compiled_converter_matches_the_type_walk(field: str, value: Any, to_wire: bool) -> None:
    t = TYPES[field]
    fast = compile_converter(t, IFACE.structs, to_wire)
    assert _outcome(lambda v: fast(v, "p"), value) == _outcome(
        lambda v: convert(t, v, "p", IFACE.structs, to_wire), value)


def _bundle(**over: Any) -> Bundle:
    base = dict(flag=True, count=3, value=1.5, name="n", raw=b"r", items=[1.0, 2],
                table={"a": 1}, maybe=None, matrix=np.zeros((2, 2)),
                small=np.zeros(3, np.float32), ints=np.zeros((1, 1, 1), np.int64),
                mask=np.zeros(2, bool), inner=Inner("i", np.arange(3, dtype=np.int32)),
                inners=[Inner("j", np.zeros(0, np.int32))], free={"x": [1]})
    return Bundle(**{**base, **over})


@given(over=st.fixed_dictionaries({}, optional={
    "count": scalars, "value": scalars, "items": values, "table": values, "maybe": scalars,
    "matrix": arrays, "inner": st.one_of(scalars, st.just(Inner("k", np.zeros(1, np.int32)))),
    "inners": values}), drop=st.sampled_from([None, "name", "inner"]))
@settings(max_examples=200, deadline=None)
def test_struct_round_trip_matches_the_type_walk(over: dict, drop: str | None) -> None:
    """Whole structs both ways, including wire dicts with a field missing or extra."""
    t = dict(IFACE.methods["echo"].args)["bundle"]
    s = IFACE.structs

    def both(v: Any, to_wire: bool) -> None:
        fast = compile_converter(t, s, to_wire)
        assert _outcome(lambda x: fast(x, "p"), v) == _outcome(
            lambda x: convert(t, x, "p", s, to_wire), v)

    b = _bundle(**over)
    both(b, True)
    kind, _ = _outcome(lambda x: convert(t, x, "p", s, True), b)
    if kind == "ok":
        wire = convert(t, b, "p", s, True)
        both(wire, False)
        if drop is not None:
            both({k: v for k, v in wire.items() if k != drop}, False)
            both({**wire, "extra": 1}, False)
