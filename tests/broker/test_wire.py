"""Wire protocol: round trips, limits, garbage, fuzzing of the header decoder."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from broker import wire
from broker.errors import WireError


@pytest.mark.parametrize("arr", [
    np.arange(12.0).reshape(3, 4)[:, ::2],                       # non-contiguous
    np.zeros((0, 5)), np.zeros(0, np.int32), np.array(3.5),      # zero-size and 0-d
    np.arange(2**20, dtype=np.float64),                           # 8 MB: zero-copy frame
    np.array([True, False]), np.arange(6, dtype=">i4"),           # big-endian is converted
    np.array([1 + 2j]),
])
def test_array_round_trip_bit_identical(arr: np.ndarray) -> None:
    frames = wire.encode({"a": arr, "nested": [{"b": arr}]})
    out = wire.decode(frames)
    for got in (out["a"], out["nested"][0]["b"]):
        assert got.shape == arr.shape and got.dtype == arr.dtype.newbyteorder("=")
        assert np.array_equal(got, arr) and got.tobytes() == np.ascontiguousarray(
            arr.astype(arr.dtype.newbyteorder("="))).tobytes()


def test_user_dict_with_marker_like_keys_is_untouched() -> None:
    data = {"$nd": 1, "dtype": "<f8", "shape": [3]}
    assert wire.decode(wire.encode({"x": data}))["x"] == data


def test_no_pickle_and_no_objects() -> None:
    with pytest.raises(WireError, match="cannot send a value of type object"):
        wire.encode({"x": object()})
    with pytest.raises(WireError, match="dtype object"):
        wire.encode({"x": np.array([None, 1], dtype=object)})


def test_limits() -> None:
    small = wire.Limits(max_header_bytes=100, max_frames=3, max_total_bytes=10000)
    with pytest.raises(WireError, match="header has"):
        wire.decode(wire.encode({"s": "x" * 200}), small)
    framed = wire.INLINE_BYTES // 8 + 1                       # the smallest framed array
    with pytest.raises(WireError, match="frames, limit is 3"):
        wire.decode(wire.encode({"a": [np.zeros(framed)] * 3}), small)
    with pytest.raises(WireError, match="bytes, limit is 10000"):
        wire.decode(wire.encode({"a": np.zeros(2000)}),
                    wire.Limits(max_header_bytes=10**6, max_total_bytes=10000))


def test_small_arrays_travel_inline_large_ones_as_frames() -> None:
    assert len(wire.encode({"a": np.zeros(wire.INLINE_BYTES // 8)})) == 1
    assert len(wire.encode({"a": np.zeros(wire.INLINE_BYTES // 8 + 1)})) == 2
    # many small arrays: inline up to INLINE_TOTAL_BYTES, then frames (the header stays
    # far below the decoder's limit), and the message decodes to the same arrays
    small = [np.full(4096, float(i)) for i in range(40)]            # 40 x 32 KiB
    frames = wire.encode({"a": small})
    assert 2 <= len(frames) <= 40 and len(frames[0]) <= wire.INLINE_TOTAL_BYTES + 4096
    out = wire.decode(frames)["a"]
    assert all(np.array_equal(x, y) for x, y in zip(out, small, strict=True))


def test_array_reference_checks() -> None:
    frames = wire.encode({"a": np.zeros(wire.INLINE_BYTES // 8 + 1)})
    assert len(frames) == 2
    with pytest.raises(WireError, match="has 16 bytes, its header declares"):
        wire.decode([frames[0], b"\x00" * 16])
    with pytest.raises(WireError, match="reference to frame 1"):
        wire.decode([frames[0]])
    bad = msgpack.packb({"a": msgpack.ExtType(1, msgpack.packb([1, "|O", [1]]))})
    with pytest.raises(WireError, match="not allowed"):
        wire.decode([bad, b"\x00" * 8])
    with pytest.raises(WireError, match="unknown msgpack extension"):
        wire.decode([msgpack.packb({"a": msgpack.ExtType(9, b"")})])


@pytest.mark.parametrize("frames", [[], [b""], [b"\xc1"], [b"\x92\x01"], [b"\x01"],
                                    [msgpack.packb([1, 2])]])
def test_garbage_is_a_wire_error(frames: list[bytes]) -> None:
    with pytest.raises(WireError):
        wire.decode(frames)


@settings(max_examples=400, deadline=None)
@given(st.lists(st.binary(max_size=64), min_size=1, max_size=4))
def test_fuzz_decoder_raises_only_wire_errors(frames: list[bytes]) -> None:
    try:
        out = wire.decode(frames)
    except WireError:
        return
    assert isinstance(out, dict)


_plain = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**63), 2**63 - 1) | st.floats(allow_nan=False)
    | st.text(max_size=8) | st.binary(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner,
                                                                 max_size=4), max_leaves=20)


@settings(max_examples=200, deadline=None)
@given(_plain)
def test_fuzz_round_trip_of_plain_data(value: object) -> None:
    assert wire.decode(wire.encode({"v": value}))["v"] == value


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=200))
def test_fuzz_request_envelope(blob: bytes) -> None:
    try:
        header = wire.decode([msgpack.packb({"v": 1, "id": 1, "iface": "X", "hash": "h",
                                             "method": "m", "args": blob})])
        wire.check_request(header)
    except WireError:
        return
    raise AssertionError("args must be a map")
