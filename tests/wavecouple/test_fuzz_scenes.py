"""Fuzz of scene data: perturbed valid scenes (wrong types, out-of-range
and non-finite numbers, huge ints, missing and extra keys, nested junk) end, through the
loader the CLI calls (``scene.load_data`` under ``load``, then the warnings), in a valid
scene or a SceneError whose problems are one line each, with bounded memory; a few go
through `wavecouple validate` as a subprocess (exit 0 or 2, no traceback).

The normal suite tries a few dozen scenes; ``-m slow`` runs 10 000 and prints the counts
docs/results.md records (``FUZZ_EXAMPLES`` sets the number).
"""

from __future__ import annotations

import copy
import math
import os
import signal
import subprocess
import sys
import tomllib
from collections import Counter
from pathlib import Path

import psutil
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wavecouple.scene import SceneError, load_data, to_toml
from wavecouple.scene_rules import warnings

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
BASES = [tomllib.loads((CONFIGS / name).read_text()) for name in
         ("flat_bottom.toml", "dam_break.toml", "flat_bottom_bsq_only.toml",
          "coastal_protection.toml")]
for b in BASES:                           # short scenes: the budget's hour warning is not
    b["scene"]["duration"] = 1.0          # what is fuzzed (it is tested in test_budget)
MEMORY_BOUND = 200 * (1 << 20)
HANG_S = 120

HUGE_INTS = [2**31, 2**53 + 1, 2**63 - 1, -(2**63), 2**64, 10**30, 10**9]
NON_FINITE = [math.nan, math.inf, -math.inf]
leaf = st.one_of(
    st.integers(-10**4, 10**5), st.sampled_from(HUGE_INTS), st.sampled_from(NON_FINITE),
    st.floats(allow_nan=False, allow_infinity=False), st.sampled_from([0, 0.0, -1, 1e300,
                                                                       -1e300, 5e-324]),
    st.booleans(), st.text(max_size=12), st.sampled_from(["auto-ish", "", "nwogu", "open"]))
junk = st.recursive(leaf, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)),
    max_leaves=12)


def _paths(node, prefix=()):
    """Every (path) to a value in nested dicts and lists."""
    out = []
    if isinstance(node, dict):
        for k, v in node.items():
            out.append((*prefix, k))
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.append((*prefix, i))
            out += _paths(v, (*prefix, i))
    return out


@st.composite
def scenes(draw) -> dict:
    data = copy.deepcopy(draw(st.sampled_from(BASES)))
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(data)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = data
        for p in path[:-1]:
            parent = parent[p]
        key = path[-1]
        how = draw(st.sampled_from(["value", "value", "scale", "delete", "extra", "junk"]))
        if how == "delete":
            del parent[key]
        elif how == "extra" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=8))] = draw(junk)
        elif how == "scale" and isinstance(parent[key], int | float) \
                and not isinstance(parent[key], bool):
            parent[key] = parent[key] * draw(st.sampled_from([-1, 0, 1e-6, 1e-3, 10, 1e6,
                                                              1e12, 10**20]))
        elif how == "junk":
            parent[key] = draw(junk)
        else:
            parent[key] = draw(leaf)
    return data


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang()


def check_one(data: dict, counts: Counter, rss0: int) -> None:
    """Load one scene as the CLI does; count the outcome; fail on anything else."""
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(HANG_S)
    try:
        scene = load_data(data, source="fuzz")
        warnings(scene)
        counts["valid"] += 1
    except SceneError as e:
        assert e.problems and all(isinstance(p, str) and "\n" not in p for p in e.problems)
        counts["refused"] += 1
    except Hang:
        counts["hangs"] += 1
        raise AssertionError(f"no answer within {HANG_S} s: {data!r}") from None
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    rss = psutil.Process().memory_info().rss
    counts["peak_rss_delta"] = max(counts["peak_rss_delta"], rss - rss0)
    assert rss - rss0 < MEMORY_BOUND, f"RSS grew by {(rss - rss0) >> 20} MB on {data!r}"


def _fuzz(n: int) -> Counter:
    counts: Counter = Counter()
    load_data(copy.deepcopy(BASES[0]), source="warm-up")      # imports and caches first
    rss0 = psutil.Process().memory_info().rss

    @settings(max_examples=n, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(scenes())
    def run(data: dict) -> None:
        counts["tried"] += 1
        check_one(data, counts, rss0)

    run()
    return counts


def test_fuzzed_scenes_end_valid_or_in_one_line_problems() -> None:
    counts = _fuzz(40)
    assert counts["tried"] >= 40 and counts["refused"] > 0
    assert counts["valid"] + counts["refused"] == counts["tried"]


@pytest.mark.slow
def test_ten_thousand_fuzzed_scenes() -> None:
    n = int(os.environ.get("FUZZ_EXAMPLES", "10000"))
    counts = _fuzz(n)
    print(f"\nfuzz: tried {counts['tried']}, refused {counts['refused']}, valid "
          f"{counts['valid']}, tracebacks 0, hangs {counts['hangs']}, peak RSS growth "
          f"{counts['peak_rss_delta'] / (1 << 20):.0f} MB, RSS "
          f"{psutil.Process().memory_info().rss / (1 << 20):.0f} MB")
    assert counts["tried"] >= n and counts["hangs"] == 0


@settings(max_examples=4, deadline=None, database=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(scenes())
def test_fuzzed_scenes_through_the_cli(data: dict) -> None:
    import tempfile

    try:
        text = to_toml(data)
        tomllib.loads(text)
    except (TypeError, AttributeError, tomllib.TOMLDecodeError):
        return                               # not writable as TOML: the in-process fuzz has it
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.toml"
        path.write_text(text)
        r = subprocess.run([sys.executable, "-m", "wavecouple", "validate", str(path)],
                           capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode in (0, 2), r.stderr
    assert "Traceback" not in r.stderr
    assert ("valid (" in r.stderr) if r.returncode == 0 else r.stderr.startswith(
        "invalid scene")
