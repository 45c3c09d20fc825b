"""Anticipated failures are one line naming the path or key and what to do, with a non-zero
exit code and no traceback (a traceback only with `wavecouple --debug`): an impossible or
unwritable --out, a missing keys folder, a public bind without keys, a full disk (which
leaves every file consistent and summary.json "failed" with the reason); `run --keys` works
with the keys `wavecouple keys DIR --client NAME` makes."""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
WAVECOUPLE = Path(sys.executable).parent / "wavecouple"
BSQ = ROOT / "configs" / "flat_bottom_bsq_only.toml"
FB = ROOT / "configs" / "flat_bottom.toml"
TINY = ["--set", "scene.duration=0.1"]


def _cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([str(WAVECOUPLE), *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def _error_line(r: subprocess.CompletedProcess, code: int, *words: str) -> str:
    """The one error line of a failed command (a scene's warnings may come first)."""
    assert r.returncode == code, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr and "Traceback" not in r.stdout, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("warning:")]
    assert len(lines) == 1 and lines[0].startswith("error:"), r.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


@contextlib.contextmanager
def _tmpfs(path: Path, options: str) -> Iterator[Path]:
    path.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=False)


def test_impossible_out_is_one_line(tmp_path: Path) -> None:
    _error_line(_cli("run", str(BSQ), "--out", "/proc/no/such/out", *TINY), 2,
                "/proc/no/such/out", "cannot create")
    f = tmp_path / "a_file"
    f.write_text("x")
    _error_line(_cli("run", str(BSQ), "--out", str(f), *TINY), 2, str(f), "not a folder")
    _error_line(_cli("run", str(BSQ), "--out", str(f / "under"), *TINY), 2, str(f / "under"))


def test_unwritable_out_is_one_line(tmp_path: Path) -> None:
    with _tmpfs(tmp_path / "ro", "ro,size=1m") as ro:
        _error_line(_cli("run", str(BSQ), "--out", str(ro / "run"), *TINY), 2,
                    str(ro / "run"), "read-only")


def test_debug_gives_the_traceback() -> None:
    r = _cli("--debug", "run", str(BSQ), "--out", "/proc/no/such/out", *TINY)
    assert r.returncode == 2 and "Traceback" in r.stderr and "/proc/no/such/out" in r.stderr


def test_missing_keys_folder_is_one_line(tmp_path: Path) -> None:
    _error_line(_cli("run", str(BSQ), "--out", str(tmp_path / "o"), "--transport", "tcp",
                     "--keys", str(tmp_path / "nokeys"), *TINY), 2,
                str(tmp_path / "nokeys"), "wavecouple keys")
    assert not (tmp_path / "o").exists()
    _error_line(_cli("serve", "components.boussinesq.service:BoussinesqService",
                     "--bind", "tcp://127.0.0.1:0", "--keys", str(tmp_path / "nokeys")), 2,
                str(tmp_path / "nokeys"))


def test_public_bind_without_keys_is_one_line() -> None:
    _error_line(_cli("serve", "components.boussinesq.service:BoussinesqService",
                     "--bind", "tcp://0.0.0.0:0", timeout=60), 2, "tcp://0.0.0.0:0", "--keys")


def test_run_keys_with_named_clients(tmp_path: Path) -> None:
    """`wavecouple keys DIR --client NAME` makes NAME.key_secret and no client.key_secret:
    run --keys takes the folder's only client key, and --client chooses among several."""
    one = tmp_path / "one"
    assert _cli("keys", str(one), "--client", "orchestrator").returncode == 0
    assert not (one / "client.key_secret").exists()
    r = _cli("run", str(BSQ), "--out", str(tmp_path / "a"), "--transport", "tcp",
             "--keys", str(one), *TINY)
    assert r.returncode == 0, r.stderr
    two = tmp_path / "two"
    assert _cli("keys", str(two), "--client", "alice", "--client", "bob").returncode == 0
    _error_line(_cli("run", str(BSQ), "--out", str(tmp_path / "b"), "--transport", "tcp",
                     "--keys", str(two), *TINY), 2, "alice, bob", "--client")
    r = _cli("run", str(BSQ), "--out", str(tmp_path / "c"), "--transport", "tcp",
             "--keys", str(two), "--client", "bob", *TINY)
    assert r.returncode == 0, r.stderr
    _error_line(_cli("run", str(BSQ), "--out", str(tmp_path / "d"), "--transport", "tcp",
                     "--keys", str(two), "--client", "carol", *TINY), 2, "carol.key_secret")


def test_full_disk_leaves_consistent_files(tmp_path: Path) -> None:
    """A coupled run writing particle frames into a 600 KiB tmpfs: it fails in one line,
    summary.json says failed and why, both .pvd series end at the same frame and every
    frame they list is a whole file, no .tmp or unlisted frame is left, gauges.csv ends
    with a whole row."""
    import meshio

    from wavecouple.plots import read_gauges

    with _tmpfs(tmp_path / f"full-{uuid.uuid4().hex[:6]}", "size=600k") as disk:
        out = disk / "run"
        r = _cli("run", str(FB), "--out", str(out), "--transport", "library",
                 "--set", "sph.dr=0.04", "--set", "scene.duration=0.5",
                 "--set", "output.every=0.02")
        assert r.returncode == 3, r.stderr
        assert "Traceback" not in r.stderr
        last = [ln for ln in r.stderr.splitlines() if ln.strip()][-1]
        assert last.startswith("failed") and "No space left on device" in last
        s = json.loads((out / "summary.json").read_text())
        assert s["status"] == "failed" and "No space left on device" in s["reason"]
        assert not list(out.rglob("*.tmp"))
        series = {}
        for name in ("fluid", "walls"):
            text = (out / "sph" / f"{name}.pvd").read_text()
            import re

            series[name] = re.findall(r'timestep="([^"]+)"[^>]*file="([^"]+)"', text)
            assert series[name], name
            for _, f in series[name]:
                meshio.read(out / "sph" / f)                 # every listed frame is whole
            listed = {f for _, f in series[name]}
            on_disk = {p.name for p in (out / "sph").glob(f"{name}_*.vtu")}
            assert on_disk == listed, (name, sorted(on_disk - listed))
        assert [t for t, _ in series["fluid"]] == [t for t, _ in series["walls"]]
        assert (out / "gauges.csv").read_bytes().endswith(b"\n")
        t, _ = read_gauges(out / "gauges.csv")
        assert t.size >= len(series["fluid"])


def test_plot_of_a_folder_that_is_not_a_run_is_one_line(tmp_path: Path) -> None:
    _error_line(_cli("plot", str(tmp_path)), 2, str(tmp_path), "not a run folder")
    (tmp_path / "gauges.csv").write_text("t,a\n0.1,x\n")
    _error_line(_cli("plot", str(tmp_path)), 2, str(tmp_path), "cannot be read")
    _error_line(_cli("plot", str(tmp_path), "--reference", str(tmp_path / "no")), 2,
                "--reference", str(tmp_path / "no"))


def test_client_key_choice(tmp_path: Path) -> None:
    from broker import keys

    keys.create(tmp_path / "std")
    assert keys.client_name(tmp_path / "std") == "client"
    keys.create(tmp_path / "one", ("orchestrator",))
    assert keys.client_name(tmp_path / "one") == "orchestrator"
    keys.create(tmp_path / "two", ("alice", "bob"))
    with pytest.raises(ValueError, match="alice, bob: choose one with --client NAME"):
        keys.client_name(tmp_path / "two")
    assert keys.client_curve(tmp_path / "two", "bob").public == \
        (tmp_path / "two" / "bob.key").read_bytes().split(b'public-key = "')[1][:40]
    with pytest.raises(FileNotFoundError, match="no such key folder"):
        keys.client_name(tmp_path / "none")


def test_full_disk_in_the_netcdf_fields_is_one_line(tmp_path: Path) -> None:
    """netCDF4 reports a full disk as a RuntimeError: the run still fails naming the file,
    summary.json (no room for a second copy) says failed and why, and stays valid JSON;
    boussinesq.nc opens with the records written before the disk filled."""
    import xarray as xr

    with _tmpfs(tmp_path / f"nc-{uuid.uuid4().hex[:6]}", "size=200k") as disk:
        out = disk / "run"
        r = _cli("run", str(BSQ), "--out", str(out), "--transport", "library",
                 "--set", "scene.duration=10")
        assert r.returncode == 3 and "Traceback" not in r.stderr, r.stderr
        last = [ln for ln in r.stderr.splitlines() if ln.strip()][-1]
        assert "boussinesq.nc: No space left on device" in last
        s = json.loads((out / "summary.json").read_text())
        assert s["status"] == "failed" and "boussinesq.nc" in s["reason"]
        assert 0 < s["sim_time_s"] < 10 and s["exchange_windows"] > 0
        assert not list(out.rglob("*.tmp"))
        with xr.open_dataset(out / "boussinesq.nc", decode_times=False) as ds:
            assert ds.sizes["t"] >= 1 and bool(ds["eta"].notnull().all())
        assert (out / "gauges.csv").read_bytes().endswith(b"\n")


def test_the_end_of_a_run_on_a_full_disk_is_written_in_place(tmp_path: Path,
                                                              monkeypatch) -> None:
    """The end of a run on a full disk when summary.json's periodic write is due: closing
    the book returns the failed status instead of raising, and summary.json holds it (the
    compact form, written in place). On the full disk a
    periodic rewrite is skipped, leaving the last copy whole (the run fails on its own
    output files, which name themselves); any other error of it names summary.json."""
    import errno

    from wavecouple import outputs, run

    with _tmpfs(tmp_path / f"end-{uuid.uuid4().hex[:6]}", "size=64k") as disk:
        # a run's summary holds more than the compact keys a full disk keeps
        book = run._SummaryBook(disk / "summary.json", {"status": "running", "reason": "",
                                                        "diagnostics": "d" * 400})
        book.open()
        with open(disk / "filler", "wb", buffering=0) as f:    # the rest of the disk
            with contextlib.suppress(OSError):
                while True:
                    f.write(b"\0" * 4096)
        book.summary._last -= 10.0                         # the last write long ago
        status, reason = book.close("failed", "boussinesq.nc: No space left on device", 3.0)
        assert status == "failed" and reason.startswith("boussinesq.nc"), reason
        s = json.loads((disk / "summary.json").read_text())
        assert s["status"] == "failed" and s["reason"].startswith("boussinesq.nc")
        # a periodic rewrite on the full disk is skipped: the last copy stays whole
        book.summary._last -= 10.0
        book.summary.update(sim_time_s=1.0)
        assert json.loads((disk / "summary.json").read_text()) == s
    # another error of a periodic rewrite, naming no file (a write's error), names it

    def failing(path, text):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(outputs, "_atomic_write", failing)
    book.summary._last -= 10.0
    with pytest.raises(OSError) as e:
        book.summary.update(sim_time_s=2.0)
    assert e.value.errno == errno.EIO and e.value.filename == str(book.path)
