"""A run: scene -> services -> coupler -> outputs, with crash safety and restart.

Ctrl-C ends the run with status ``interrupted``; a dead service with ``failed`` naming the
component and its last stderr lines; either way the other services are stopped and every
file is valid up to the last completed window. ``restart`` resumes from the checkpoint
that ``coupling.checkpoint_every`` makes the run write.

A run owns its ``--out`` folder: it refuses a folder that is not empty unless it resumes the
run there (``restart``) or replaces it (``overwrite``). ``overwrite`` removes the entries of
the run layout (``RUN_LAYOUT``: the files wavecouple.outputs lists, the checkpoint, sph/,
logs/ and the figures of ``wavecouple plot``) and leaves any other file alone; it refuses a
non-empty folder without a summary.json, which is not a run's. The checkpoint carries the
sha256 of the resolved scene (``scene_sha256``) and the code version; a restart whose scene
or version differs is refused naming both. Every refusal (``RunError``) comes before any file
in the folder is changed, and so does a checkpoint the services refuse to restore.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import platform
import shutil
import signal
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import wavecouple
from broker.errors import RemoteError, ServiceDied
from broker.launcher import Launcher
from components.coupler.algorithm import Coupler, CouplingSettings, Window
from interfaces.particle_model import ParticleModelClient
from interfaces.wave_model import WaveModelClient
from wavecouple import outputs
from wavecouple import progress as progress_mod
from wavecouple.checkpoint import check_restart, save_checkpoint, scene_sha256
from wavecouple.checkpoint import load_checkpoint as load_checkpoint  # the run's API, here too
from wavecouple.run_errors import RunError
from wavecouple.run_errors import describe_os_error as _describe_os_error
from wavecouple.scene import Scene, SceneError, depth_at, to_toml
from wavecouple.scene_rules import interface_x
from wavecouple.writers import RunWriters, tidy, writing

EXIT_FAILED, EXIT_INTERRUPTED, EXIT_TERMINATED = 3, 130, 143   # 128 + SIGINT, + SIGTERM

# what a run writes in its --out folder, and what --overwrite removes
RUN_LAYOUT = ("summary.json", "scene.resolved.toml", "gauges.csv", "probes.csv",
              "boussinesq.nc", "gauges.nc", "probes.nc", "checkpoint.bin", "sph", "logs",
              "flume.png", "pressure.png", "gauges.png")


@dataclass
class RunResult:
    status: str
    reason: str
    out: Path
    summary: dict[str, Any]
    terminated: bool = False          # interrupted by SIGTERM rather than SIGINT

    @property
    def exit_code(self) -> int:
        if self.status == "interrupted":
            return EXIT_TERMINATED if self.terminated else EXIT_INTERRUPTED
        return 0 if self.status == "completed" else EXIT_FAILED


def prepare_out(out: Path, overwrite: bool = False) -> None:
    """Make ``out`` an empty folder the run owns, or refuse (RunError) leaving it as it was:
    a folder with files needs ``overwrite``, which clears only a run's folder."""
    if out.exists() and not out.is_dir():
        raise RunError(f"--out {out}: exists and is not a folder; give a folder path")
    entries = sorted(p.name for p in out.iterdir()) if out.is_dir() else []
    if entries:
        summary = out / "summary.json"
        if not overwrite:
            more = ", ..." if len(entries) > 3 else ""
            what = f"the run {_status_of(summary)}" if summary.exists() else \
                f"{len(entries)} entries: {', '.join(entries[:3])}{more}"
            raise RunError(f"--out {out}: not empty (holds {what}); pass --restart to resume "
                           "the run there, --overwrite to replace it, or choose a new folder")
        if not summary.exists():
            raise RunError(f"--out {out}: not empty and has no summary.json, so it is not a "
                           "wavecouple run folder and --overwrite does not clear it; choose a "
                           "new or empty folder")
        for name in entries:
            if name in RUN_LAYOUT or name.endswith(".tmp"):
                p = out / name
                try:
                    shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
                except OSError as e:
                    raise RunError(f"--overwrite: cannot remove "
                                   f"{_describe_os_error(e, p)}") from None
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RunError(f"--out {out}: cannot create the folder "
                       f"({_describe_os_error(e, out)})") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise RunError(f"--out {out}: not writable (choose a folder you can write)")


def _status_of(summary: Path) -> str:
    try:
        d = json.loads(summary.read_text())
        return f"{d.get('scene', '?')!r}, {d.get('status', '?')} at t = {d.get('sim_time_s')} s"
    except (OSError, ValueError, AttributeError):
        return "whose summary.json cannot be read"


def split_gauges(scene: Scene) -> tuple[list[tuple[str, float]], list[tuple[str, float]]]:
    """Which model measures each gauge: SPH beyond the interface, the wave model elsewhere."""
    wave, sph = [], []
    b, s = scene.boussinesq, scene.sph
    pts = scene.bathymetry.points
    edge = interface_x(scene) if (s is not None and scene.coupling.mode != "none") else None
    for g in scene.gauges:
        in_sph = s is not None and s.x0 <= g.x <= s.x1 and (edge is None or g.x > edge)
        bx0 = (b.x0 if b.x0 is not None else pts[0][0]) if b else math.inf
        bx1 = (b.x1 if b.x1 is not None else pts[-1][0]) if b else -math.inf
        if in_sph:
            sph.append((g.name, g.x))
        elif b is not None and bx0 <= g.x <= bx1:
            wave.append((g.name, g.x))
        else:
            raise SceneError([f"gauges: {g.name!r} at x = {g.x} lies outside every modelled "
                              "domain"])
    return wave, sph


def coupling_settings(scene: Scene) -> CouplingSettings:
    wave, sph = split_gauges(scene)
    window = scene.boussinesq.dt if scene.boussinesq is not None else scene.output.every
    c = scene.coupling
    return CouplingSettings(mode=c.mode, window=window, duration=scene.scene.duration,
                            g=scene.scene.g, tolerance=c.tolerance,
                            max_iterations=c.max_iterations, relaxation=c.relaxation,
                            pipeline=c.pipeline, feedback=c.feedback,
                            feedback_detrend=c.feedback_detrend,
                            feedback_delay=c.feedback_delay,
                            snapshot_every=scene.output.every,
                            checkpoint_every=c.checkpoint_every, wave_gauges=tuple(wave),
                            sph_gauges=tuple(sph), **still_water(scene))


def still_water(scene: Scene) -> dict[str, float]:
    """The coupler's still-water tolerances at the interface from
    coupling.sph_start_tolerance: a fraction of the wave height (of the depth without one)
    for |eta|, of sqrt(g h) for |u| and |w|."""
    f = scene.coupling.sph_start_tolerance
    if scene.sph is None or scene.coupling.mode == "none" or f == 0:
        return {"still_eta": 0.0, "still_u": 0.0}
    h = depth_at(scene.bathymetry.points, interface_x(scene))
    height = scene.waves.height if scene.waves.height is not None else h
    return {"still_eta": f * height, "still_u": f * math.sqrt(scene.scene.g * max(h, 0.0))}


class Terminated(KeyboardInterrupt):
    """SIGTERM, turned into an interrupt so that a run ends as `interrupted`, its services
    stopped and its files closed, as on Ctrl-C (batch systems send SIGTERM at their limit)."""


@dataclass
class _Signals:
    """What came during the run: SIGTERM, SIGINT."""

    terminated: threading.Event
    interrupted: threading.Event


@contextlib.contextmanager
def _interrupting_signals() -> Iterator[_Signals]:
    """SIGTERM raises Terminated, and SIGINT (unless it is ignored, as a background job's
    is) KeyboardInterrupt; the events they set let the window loop raise them again, since
    an exception raised by a handler that fires inside a finaliser is dropped (the run
    would go on)."""
    seen = _Signals(threading.Event(), threading.Event())
    if threading.current_thread() is not threading.main_thread():
        yield seen                                # signals reach the main thread only
        return

    def on_term(signum: int, frame: Any) -> None:
        seen.terminated.set()
        raise Terminated(f"signal {signum}")

    def on_int(signum: int, frame: Any) -> None:
        seen.interrupted.set()
        raise KeyboardInterrupt(f"signal {signum}")

    previous = signal.signal(signal.SIGTERM, on_term)
    previous_int = signal.getsignal(signal.SIGINT)
    if previous_int is signal.default_int_handler:
        signal.signal(signal.SIGINT, on_int)
    try:
        yield seen
    finally:
        signal.signal(signal.SIGTERM, previous)
        if previous_int is signal.default_int_handler:
            signal.signal(signal.SIGINT, previous_int)


@contextlib.contextmanager
def _numba_threads(threads: int | None, transport: str,
                   connect: dict[str, str]) -> Iterator[dict[str, str] | None]:
    """The environment of spawned services for ``threads`` numba threads; with the
    library transport (the services' code runs in this thread) set here for the run."""
    if threads is None:
        yield None
        return
    _check_threads(threads, transport, connect)
    if transport != "library":
        yield {"NUMBA_NUM_THREADS": str(threads)}
        return
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        yield None
    finally:
        numba.set_num_threads(before)


def _check_threads(threads: int | None, transport: str, connect: dict[str, str]) -> None:
    if threads is None:
        return
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise RunError(f"threads {threads!r}: expected a whole number >= 1")
    if connect:
        raise RunError("threads: the services given by connect run with their own thread "
                       "count (set NUMBA_NUM_THREADS where they are started)")
    if transport == "inproc":
        raise RunError("threads: not available with transport 'inproc' (its services run in "
                       "threads of this process, whose numba thread count cannot be set from "
                       "here); use library, ipc or tcp")
    if transport == "library":
        import numba

        if threads > numba.config.NUMBA_NUM_THREADS:
            raise RunError(f"threads {threads}: this process has at most "
                           f"{numba.config.NUMBA_NUM_THREADS} numba threads "
                           "(NUMBA_NUM_THREADS)")


@contextlib.contextmanager
def _claim(out: Path, create: bool) -> Iterator[None]:
    """Hold an exclusive lock on the folder ``out`` for the run (flock on the folder itself,
    so no file is added and the kernel drops it when the process ends, crash included): a
    second run into the same folder is refused before it looks at, clears or writes anything.
    ``create``: make a missing folder first (a new run); a missing folder is otherwise left
    for the caller to refuse (a restart)."""
    import fcntl

    if not out.exists() and create:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise RunError(f"--out {out}: cannot create the folder "
                           f"({_describe_os_error(e, out)})") from None
    if not out.is_dir():
        yield
        return
    try:
        fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    except OSError as e:
        raise RunError(f"--out {out}: cannot open the folder ({_describe_os_error(e, out)})") \
            from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RunError(f"--out {out}: another run is writing there; wait for it to end or "
                           "choose another folder") from None
        yield
    finally:
        os.close(fd)


def execute(scene: Scene, out: Path, *, transport: str | None = None,
            connect: dict[str, str] | None = None, keys: Path | None = None,
            client: str | None = None, broker: str | None = None, restart: bool = False,
            overwrite: bool = False, progress: bool | progress_mod.Progress = False,
            stop_after_windows: int | None = None,
            _resume: tuple[Scene, dict] | None = None, threads: int | None = None) -> RunResult:
    """Run a validated scene into ``out``, an empty or new folder (``overwrite``: a run's
    folder, cleared first), or resume the run there (``restart``: the same scene). RunError
    (nothing in ``out`` changed) for a folder or checkpoint that does not fit. ``keys`` and
    ``client``: a `wavecouple keys` folder and the client key name in it. ``progress``: True
    for a bar on a terminal and plain lines elsewhere (wavecouple.progress), or a writer.
    ``threads``: numba threads of each service the run starts (default: numba's,
    NUMBA_NUM_THREADS or the cores). ``stop_after_windows`` is for tests."""
    if restart and overwrite:
        raise RunError("--restart and --overwrite: choose one (resume the run in --out, or "
                       "replace it)")
    if keys is not None:
        from broker import keys as keymod

        if not Path(keys).is_dir():
            raise RunError(f"--keys {keys}: no such folder (create one with `wavecouple keys "
                           f"{keys}`)")
        try:
            keymod.client_curve(keys, client)
        except (OSError, ValueError) as e:
            raise RunError(f"--keys: {e}") from None
    _check_threads(threads, transport or scene.coupling.transport,
                   {**scene.coupling.connect, **(connect or {})})
    with _claim(out, create=not restart):
        return _execute(scene, out, transport=transport, connect=connect, keys=keys,
                        client=client, broker=broker, restart=restart, overwrite=overwrite,
                        progress=progress, stop_after_windows=stop_after_windows,
                        _resume=_resume, threads=threads)


def _execute(scene: Scene, out: Path, *, transport: str | None, connect: dict[str, str] | None,
             keys: Path | None, client: str | None, broker: str | None, restart: bool,
             overwrite: bool, progress: bool | progress_mod.Progress,
             stop_after_windows: int | None, _resume: tuple[Scene, dict] | None,
             threads: int | None) -> RunResult:
    """The run of ``execute`` (its arguments checked), in a folder this process holds:
    1. the folder: the checkpoint to resume from (a restart) or the folder emptied;
    2. scene.resolved.toml and summary.json (a restart's summary once its checkpoint is in);
    3. the services started and set up, a restart's checkpoint restored into them;
    4. the output files opened, the windows run (each one written as it ends, a checkpoint
       every coupling.checkpoint_every), the services' diagnostics taken and finalised;
    5. the status from how it ended; the files closed (tidied after an I/O failure) and
       summary.json written last."""
    if restart:
        _, ckpt = _resume if _resume is not None else check_restart(out, scene)
    else:
        prepare_out(out, overwrite)
        ckpt = None
    c = scene.coupling
    transport = transport or c.transport
    connect = {**c.connect, **(connect or {})}
    settings = coupling_settings(scene)
    resolved = scene.resolved()
    scene_hash = scene_sha256(scene)
    prov = outputs.provenance(scene_hash, scene)
    book = _SummaryBook(out / "summary.json", _summary_base(scene, scene_hash, transport))
    log_dir, made_logs = out / "logs", None   # made_logs: a restart's, removed if it fails
    if ckpt is not None:
        log_dir, made_logs = book.resuming(log_dir, ckpt)
    else:
        try:
            outputs.write_scene(out / "scene.resolved.toml", to_toml(resolved))
        except OSError as e:
            raise RunError("cannot write "
                           f"{_describe_os_error(e, out / 'scene.resolved.toml')}") from None
        book.open()
    t_start = time.perf_counter()
    status, reason, terminated_by_signal, io_failed = "completed", "", False, False
    writers = RunWriters(out)
    bar = progress_mod.make(progress)
    bar.begin(scene.scene.duration, settings.n_windows, scene.sph is not None)
    models = _Models()
    with _numba_threads(threads, transport, connect) as thread_env, \
            Launcher(log_dir=log_dir, keys=keys, client=client,
                     broker=broker or c.broker) as launcher, \
            _interrupting_signals() as signals:
        try:
            t_setup = time.perf_counter()
            bar.compiling()               # numba compiles in the services' setup
            models.start(launcher, scene, transport, connect, thread_env)
            coupler = _set_up(models, settings, resolved, out, book, bar,
                              concurrent=transport in ("ipc", "tcp") or bool(connect))
            if ckpt is not None:          # the services check it whole before taking it
                _restore(coupler, ckpt)
                book.open()
                made_logs = None          # the restart is under way: its logs stay
            writers.open(scene, settings, coupler, models.sph,
                         float(ckpt["state"]["t"]) if ckpt is not None else None,
                         prov)
            observe = _Observer(writers, book, coupler, bar, signals, stop_after_windows,
                                t_start)
            if ckpt is None:
                observe(coupler.initial_window())
            book.record(setup_s=time.perf_counter() - t_setup)
            coupler.run(observe, functools.partial(_save, out / "checkpoint.bin", scene_hash,
                                                   coupler))
            _finish(models, coupler, book)
        except Terminated:
            status, reason = "interrupted", "terminated (SIGTERM, e.g. a batch system's limit)"
            terminated_by_signal = True
        except KeyboardInterrupt:
            status, reason = "interrupted", "interrupted by the user (SIGINT)"
        except ServiceDied as e:
            status, reason = "failed", str(e)
        except OSError as e:
            status, reason = "failed", _describe_os_error(e)
            io_failed = True
        except (RemoteError, SceneError, ValueError, RuntimeError, RunError) as e:
            status, reason = "failed", f"{type(e).__name__}: {e}"
            try:                  # a model that refused to go on can still say where it was
                if book.summary is not None:
                    book.summary.update(diagnostics=models.diagnostics())
            except Exception:  # best effort: the failure itself is what gets reported
                pass
        finally:
            bar.stop()
            writers.close()
    return _ended(out, book, status, reason, terminated_by_signal, io_failed, made_logs,
                  time.perf_counter() - t_start)


def _ended(out: Path, book: _SummaryBook, status: str, reason: str, terminated: bool,
           io_failed: bool, made_logs: Path | None, wall_time_s: float) -> RunResult:
    """The run's result once its services are stopped: the folder tidied after an I/O
    failure; summary.json written, or for a restart that never got its checkpoint in,
    nothing in the folder changed (its new log folder removed)."""
    if io_failed:
        tidy(out)
    if book.summary is None:
        if made_logs is not None:
            shutil.rmtree(made_logs, ignore_errors=True)
        return RunResult(status, f"the restart ended before its checkpoint was restored, "
                         f"so nothing in {out} was changed: {reason}",
                         out, {**book.base, **book.early, "status": status, "reason": reason},
                         terminated)
    status, reason = book.close(status, reason, wall_time_s)
    return RunResult(status, reason, out, book.summary.data, terminated)


def _summary_base(scene: Scene, scene_hash: str, transport: str) -> dict[str, Any]:
    """summary.json as a run starts: every key it will have, with no result yet."""
    import numba

    return {
        "status": "running", "scene": scene.scene.name, "scene_sha256": scene_hash,
        "mode": scene.coupling.mode, "transport": transport,
        "wall_time_s": 0.0, "sim_time_s": 0.0, "exchange_windows": 0, "bsq_steps": 0,
        "sph_steps": 0, "sph_start_s": None, "sph_particles": {"min": None, "max": None},
        "jit_compile_s": None, "restarts": 0,
        "mass_error_rel": None, "versions": {
            "wavecouple": wavecouple.__version__, "python": platform.python_version(),
            "numba": numba.__version__}}


class _SummaryBook:
    """The run's summary.json. ``record`` before ``open`` keeps what it is given for the
    file: a restart opens it only once its checkpoint is in, so a restart that fails before
    leaves the folder's summary as it was."""

    def __init__(self, path: Path, base: dict[str, Any]) -> None:
        self.path, self.base = path, base
        self.early: dict[str, Any] = {}
        self.summary: outputs.Summary | None = None

    def resuming(self, log_dir: Path, ckpt: dict) -> tuple[Path, Path | None]:
        """A restart: its count and start time in the summary; its log folder (a
        restart-N folder in ``log_dir``) and the folder to remove if it fails."""
        self.base["restarts"] = _previous_restarts(self.path) + 1
        self.base["resumed_from_t"] = float(ckpt["state"]["t"])
        made = log_dir if not log_dir.exists() else None
        log_dir = log_dir / f"restart-{self.base['restarts']}"
        return log_dir, made or log_dir

    def open(self) -> None:
        try:
            self.summary = outputs.Summary(self.path, {**self.base, **self.early})
        except OSError as e:
            raise RunError(f"cannot write {_describe_os_error(e, self.path)}") from None

    def record(self, **kw: Any) -> None:
        if self.summary is None:
            self.early.update(kw)
        else:
            self.summary.update(**kw)

    def window(self, w: Window, totals: dict[str, Any], wall_time_s: float) -> None:
        """Where the run is after window ``w``."""
        self.record(wall_time_s=wall_time_s, sim_time_s=w.t, exchange_windows=w.n,
                    bsq_steps=totals["bsq_steps"], sph_steps=totals["sph_steps"],
                    sph_start_s=totals["sph_start_s"],
                    sph_particles={"min": totals["sph_particles_min"],
                                   "max": totals["sph_particles_max"]})

    def close(self, status: str, reason: str, wall_time_s: float) -> tuple[str, str]:
        """The run's end written; the status and reason returned, ``failed`` if summary.json
        itself cannot be written (e.g. the disk is full: the run's status is what matters)."""
        assert self.summary is not None
        try:
            # forced: on a full disk only a forced write falls back to the compact form
            self.summary.update(force=True, status=status, reason=reason,
                                wall_time_s=wall_time_s)
        except OSError as e:
            return "failed", (f"{reason}; and summary.json could not be written: "
                              f"{_describe_os_error(e)}")
        return status, reason


@dataclass
class _Models:
    """The services of a run: a wave model and/or a particle model (None: not in the scene,
    or not started yet)."""

    wave: WaveModelClient | None = None
    sph: ParticleModelClient | None = None

    def start(self, launcher: Launcher, scene: Scene, transport: str, connect: dict[str, str],
              env: dict[str, str] | None) -> None:
        """The scene's services started side by side (Launcher.start_many)."""
        c = scene.coupling
        requests: list[tuple[type, str, dict[str, Any]]] = []
        if scene.boussinesq is not None:
            requests.append((WaveModelClient, c.wave_target, {
                "name": "wave", "transport_name": transport, "connect": connect.get("wave"),
                "env": env}))
        if scene.sph is not None:
            from components.sph.mpi.launch import sph_launch

            kw = sph_launch(scene.sph.ranks, c.sph_target, transport, connect.get("sph"))
            requests.append((ParticleModelClient, kw.pop("target"), {
                "name": "sph", "transport_name": transport, "connect": connect.get("sph"),
                "env": env, **kw}))
        clients = dict(zip((kw["name"] for _, _, kw in requests),
                           launcher.start_many(requests), strict=True))
        self.wave, self.sph = clients.get("wave"), clients.get("sph")

    def diagnostics(self) -> dict[str, Any]:
        return _diagnostics(self.wave, self.sph)

    def finalize(self) -> None:
        """Services end with the run they served."""
        for model in (self.wave, self.sph):
            if model is not None:
                model.finalize()


def _set_up(models: _Models, settings: CouplingSettings, resolved: dict, out: Path,
            book: _SummaryBook, bar: Any, concurrent: bool) -> Coupler:
    """The coupler over the started services, set up with the resolved scene; the derived
    values appended to scene.resolved.toml, the compile times recorded."""
    coupler = Coupler(models.wave, models.sph, settings)
    coupler.setup(resolved, concurrent=concurrent)
    outputs.append_derived(out / "scene.resolved.toml", outputs.derived_values(
        settings, coupler.grid, coupler.domain))
    jit = models.diagnostics()
    book.record(jit_compile_s=jit["jit_compile_s"],
                jit_compile_by_service_s=jit["jit_compile_by_service_s"])
    bar.kernels_ready(jit["jit_compile_by_service_s"])
    return coupler


def _restore(coupler: Coupler, ckpt: dict) -> None:
    """A restart: the services take the checkpoint's state, the coupler its totals (SPH's
    start time comes with the state)."""
    coupler.restore(ckpt["state"])
    coupler.totals.update({k: v for k, v in (ckpt.get("totals") or {}).items()
                           if k in coupler.totals and k != "sph_start_s"})


@dataclass
class _Observer:
    """Called after every window: its outputs written, summary.json and the progress brought
    up to it; then the run ends if SIGTERM or SIGINT came during the window (the handler's own
    exception may have been dropped) or at ``stop_after_windows``."""

    writers: RunWriters
    book: _SummaryBook
    coupler: Coupler
    bar: Any
    signals: _Signals
    stop_after_windows: int | None
    t_start: float

    def __call__(self, w: Window) -> None:
        self.writers.write(w)
        self.book.window(w, self.coupler.totals, time.perf_counter() - self.t_start)
        self.bar.update(w)
        if self.signals.terminated.is_set():
            raise Terminated("SIGTERM")
        if self.signals.interrupted.is_set():
            raise KeyboardInterrupt("SIGINT")
        if self.stop_after_windows is not None and w.n >= self.stop_after_windows:
            raise KeyboardInterrupt("stop_after_windows")


def _save(path: Path, scene_hash: str, coupler: Coupler, state: dict) -> None:
    """The coupler's ``state`` as the run's checkpoint, with what a restart checks it by."""
    meta = {"scene_sha256": scene_hash, "wavecouple": wavecouple.__version__,
            "totals": dict(coupler.totals)}
    with writing(path):
        save_checkpoint(path, state, meta)


def _finish(models: _Models, coupler: Coupler, book: _SummaryBook) -> None:
    """The run's last diagnostics and coupling totals recorded; the services finalised."""
    diag = models.diagnostics()
    book.record(diagnostics=diag, mass_error_rel=diag.get("mass_error_rel"),
                jit_compile_s=diag.get("jit_compile_s"),
                jit_compile_by_service_s=diag.get("jit_compile_by_service_s"),
                coupling=coupler.totals)
    models.finalize()


def _previous_restarts(summary: Path) -> int:
    try:
        n = json.loads(summary.read_text()).get("restarts", 0)
    except (OSError, ValueError, AttributeError):
        return 0
    return n if isinstance(n, int) and n >= 0 else 0


def _diagnostics(wave: Any, sph: Any) -> dict[str, Any]:
    d: dict[str, Any] = {}
    jit: dict[str, float] = {}
    errs = []
    for name, model in (("wave", wave), ("sph", sph)):
        if model is None:
            continue
        diag = model.diagnostics()
        d[name] = diag
        jit[name] = float(diag.get("jit_compile_s", 0.0) or 0.0)
        if diag.get("mass_error_rel") is not None:
            errs.append(abs(float(diag["mass_error_rel"])))
    d["jit_compile_s"] = sum(jit.values())    # every service's numba compile / cache load
    d["jit_compile_by_service_s"] = jit
    d["mass_error_rel"] = max(errs) if errs else None
    return d


def restart(out: Path, scene: Scene | None = None, **kw: Any) -> RunResult:
    """Resume the run in ``out`` from its last checkpoint, with the scene it was started
    with (``scene``, when given, must be that scene); RunError if it cannot."""
    resume = check_restart(out, scene)
    return execute(resume[0], out, restart=True, _resume=resume, **kw)


def stderr_is_tty() -> bool:
    return sys.stderr.isatty()


class _CallableModule(type(sys)):
    """This module, callable: ``wavecouple.run(scene, out, ...)`` is wavecouple.api.run
    (the package attribute ``run`` is this module, which the run driver's users import)."""

    def __call__(self, *args: Any, **kw: Any) -> Any:
        from wavecouple.api import run as api_run

        return api_run(*args, **kw)


sys.modules[__name__].__class__ = _CallableModule
