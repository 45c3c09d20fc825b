"""The `wavecouple` command line (typer + rich). Only commands that work are registered."""

from __future__ import annotations

import faulthandler
import signal
import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from typer.core import TyperCommand, TyperGroup


def _flags_without_type(params: list[Any]) -> None:
    """A flag takes no value, but typer's rich help (0.2x) prints a `<bool>` type after
    every flag, `--x/--no-x` pairs and `--help` included: hide the type column of flags."""
    for p in params:
        if getattr(p, "is_flag", False):
            p.display_type_rich = lambda ctx: None     # the instance's, not the class's


class _Command(TyperCommand):
    def format_help(self, ctx: Any, formatter: Any) -> None:
        _flags_without_type(self.get_params(ctx))
        super().format_help(ctx, formatter)


class _Group(TyperGroup):
    def format_help(self, ctx: Any, formatter: Any) -> None:
        _flags_without_type(self.get_params(ctx))
        super().format_help(ctx, formatter)


class _Typer(typer.Typer):
    """typer.Typer whose groups and commands print flags without a `<bool>` type."""

    def __init__(self, **kw: Any) -> None:
        super().__init__(cls=_Group, **kw)

    def __call__(self, *args: Any, **kw: Any) -> Any:
        """The command line: an error no command anticipated is one line naming its type
        and message, exit code 1; its traceback only with --debug. SIGUSR1 prints every
        thread's stack to stderr (where a run that does not respond is waiting)."""
        if hasattr(signal, "SIGUSR1"):
            faulthandler.register(signal.SIGUSR1, all_threads=True)
        try:
            return super().__call__(*args, **kw)
        except Exception as e:
            if _DEBUG:
                raise
            _error(f"{type(e).__name__}: {' '.join(str(e).split())} (an unexpected failure: "
                   "run again with --debug for the traceback, and report it)")
            sys.exit(1)

    def command(self, *args: Any, **kw: Any) -> Any:
        kw.setdefault("cls", _Command)
        return super().command(*args, **kw)


app = _Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
             help="Couple a 1-D Boussinesq wave model with 2-D SPH, each as a service.")
_DEBUG = False      # --debug: tracebacks instead of one-line errors
console = Console(stderr=True, soft_wrap=True, highlight=False)


def _version(value: bool) -> None:
    if value:
        from importlib.metadata import PackageNotFoundError, version

        try:
            v = version("wavecouple")
        except PackageNotFoundError:   # a source tree that was never installed
            from wavecouple import __version__ as v
        typer.echo(f"wavecouple {v}")
        raise typer.Exit()


@app.callback()
def _main(show_version: bool = typer.Option(False, "--version", callback=_version,
                                            is_eager=True, help="print the version and exit"),
          debug: bool = typer.Option(False, "--debug",
                                     help="print a traceback with an error (before the "
                                          "command: wavecouple --debug run ...)")
          ) -> None:
    """Couple a 1-D Boussinesq wave model with 2-D SPH, each as a service."""
    global _DEBUG
    _DEBUG = debug


def _error(e: object) -> None:
    """Print an error message as one line of text (rich would read "[...]" in it as
    markup), with the traceback of the exception being handled under --debug."""
    if _DEBUG and sys.exc_info()[0] is not None:
        import traceback

        traceback.print_exc()
    console.print(f"[red]error:[/red] {escape(' '.join(str(e).split()))}")


@app.command()
def gen(check: bool = typer.Option(False, "--check", help="fail if a generated stub is stale"),
        directory: Path = typer.Argument(None, help="folder of .ci files (default: interfaces/)")
        ) -> None:
    """Generate interfaces/<name>.py from every interfaces/<name>.ci."""
    from broker import codegen
    from broker.errors import InterfaceError

    try:
        problems = codegen.run(directory or codegen.DEFAULT_DIR, check=check)
        if directory is None:
            problems += codegen.run(codegen.BROKER_DIR, check=check)
    except InterfaceError as e:
        _error(e)
        raise typer.Exit(2) from None
    for p in problems:
        console.print(f"[red]{escape(str(p))}[/red]")
    if problems:
        raise typer.Exit(1)
    console.print("generated stubs are up to date" if check else "generated")


@app.command("scene-keys")
def scene_keys(check: bool = typer.Option(False, "--check",
                                          help="fail if docs/scenes.md's key tables are stale")
               ) -> None:
    """Write docs/scenes.md's key tables from the options models and the rules tables."""
    from wavecouple import docs

    problems = docs.write(check=check)
    for p in problems:
        console.print(f"[red]{escape(p)}[/red]")
    if problems:
        raise typer.Exit(1)
    console.print(f"{docs.DOCS.name}: key tables are up to date" if check else
                  f"wrote the key tables of {docs.DOCS}")


class _OnClientLoss(StrEnum):
    wait = "wait"
    exit = "exit"


# the options of broker/service.py's main(), which does the work; test_cli checks that
# every option it parses is listed here
@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def serve(ctx: typer.Context,
          target: str = typer.Argument(..., metavar="MODULE:CLASS",
                                       help="the service class, a subclass of a generated "
                                            "*Service, e.g. components.sph.service:SPHService"),
          bind: str = typer.Option("tcp://127.0.0.1:0", "--bind",
                                   help="endpoint to bind: tcp://HOST:PORT (port 0 picks a "
                                        "free one; a public host needs --keys), ipc://PATH "
                                        "or inproc://NAME"),
          name: str = typer.Option(None, "--name",
                                   help="component name in messages and logs, and with "
                                        "--register the name clients resolve as @NAME "
                                        "(default: the class name)"),
          keys_dir: Path = typer.Option(None, "--keys",
                                        help="CurveZMQ key folder from `wavecouple keys` "
                                             "(needed for a public bind)"),
          on_client_loss: _OnClientLoss = typer.Option(
              _OnClientLoss.wait, "--on-client-loss",
              help="when every client has stopped heartbeating: keep serving (wait) or exit"),
          client_loss_after: float = typer.Option(
              None, "--client-loss-after", metavar="SECONDS",
              help="with --on-client-loss exit: how long every client must be silent first "
                   "(default: broker.rpc.HUNG_AFTER_S = 30 s; short limits kill healthy "
                   "runs on a busy host)"),
          parent_pid: int = typer.Option(None, "--parent-pid",
                                         help="exit when this process is no longer the "
                                              "parent (the launcher sets it)"),
          watch_pid: int = typer.Option(None, "--watch-pid",
                                        help="exit when this process is gone (the launcher "
                                             "sets it instead of --parent-pid under mpiexec)"),
          register: str = typer.Option(None, "--register", metavar="BROKER",
                                       help="register under --name with the broker (registry) "
                                            "at this address"),
          advertise: str = typer.Option(None, "--advertise",
                                        help="address to register (default: the bound one, a "
                                             "wildcard host replaced by this host's IP)"),
          orphan_cleanup: Path = typer.Option(None, "--orphan-cleanup", metavar="DIR",
                                              help="a folder the launcher made for this "
                                                   "service's log: removed if the service "
                                                   "exits after its launcher died (the "
                                                   "launcher sets it)"),
          ) -> None:
    """Serve a service class over ZeroMQ until its finalize call or a signal; prints
    WAVECOUPLE-READY with its endpoint when it is listening."""
    from broker import service

    args = [target, "--bind", bind, "--on-client-loss", on_client_loss.value]
    for flag, value in (("--name", name), ("--keys", keys_dir),
                        ("--client-loss-after", client_loss_after),
                        ("--parent-pid", parent_pid), ("--watch-pid", watch_pid),
                        ("--register", register),
                        ("--advertise", advertise), ("--orphan-cleanup", orphan_cleanup)):
        if value is not None:
            args += [flag, str(value)]
    try:
        code = service.main(args + list(ctx.args))   # anything else: service.main's error
    except KeyboardInterrupt:
        code = 130
    except _SERVE_ERRORS() as e:
        _error(_serve_message(e))
        code = 2
    raise typer.Exit(code)


def _SERVE_ERRORS() -> tuple[type[BaseException], ...]:  # noqa: N802 - a constant, made late
    """What starting a service or broker anticipates: bad options, keys, a bind refused
    (public without keys, address in use), files that cannot be read."""
    import zmq

    from broker.errors import BrokerError

    return (ValueError, BrokerError, OSError, zmq.ZMQError, ImportError)


def _serve_message(e: BaseException) -> str:
    import zmq

    if isinstance(e, zmq.ZMQError):
        return f"cannot bind or connect: {e} (check --bind: the address may be in use)"
    if isinstance(e, OSError) and e.filename is not None:
        return f"{e.filename}: {e.strerror}"
    return str(e)


@app.command("broker")
def broker_cmd(bind: str = typer.Option("tcp://127.0.0.1:5550", "--bind",
                                        help="where services register and clients look up"),
               keys_dir: Path = typer.Option(None, "--keys",
                                             help="CurveZMQ keys (needed for public binds)")
               ) -> None:
    """Run the registry: services register by name, clients resolve @NAME through it."""
    from broker import service

    args = ["broker.naming:RegistryService", "--bind", bind, "--name", "broker"]
    if keys_dir is not None:
        args += ["--keys", str(keys_dir)]
    try:
        code = service.main(args)
    except KeyboardInterrupt:
        code = 130
    except _SERVE_ERRORS() as e:
        _error(_serve_message(e))
        code = 2
    raise typer.Exit(code)


@app.command("ls")
def ls_cmd(broker: str = typer.Option(..., "--broker", help="the registry's address"),
           keys_dir: Path = typer.Option(None, "--keys", help="CurveZMQ keys (remote broker)"),
           client: str = typer.Option(None, "--client", metavar="NAME",
                                      help="the client key in --keys (default: client, or "
                                           "the folder's only client key)")
           ) -> None:
    """List the live services a broker knows: name, interface, version, host, uptime, load."""
    import time

    from rich.table import Table

    from broker import keys as keymod
    from broker.errors import BrokerError
    from broker.registry import RegistryClient

    try:
        curve = keymod.client_curve(keys_dir, client) if keys_dir else None   # else the user's
    except (OSError, ValueError) as e:
        _error(f"--keys: {e}")
        raise typer.Exit(2) from None
    try:
        with RegistryClient.connect(broker, component="broker", curve=curve,
                                    connect_timeout=5.0) as reg:
            entries = reg.list_services()
    except BrokerError as e:
        _error(e)
        raise typer.Exit(2) from None
    table = Table("name", "interface", "version", "hash", "endpoint", "host", "pid",
                  "uptime (s)", "state", "busy", "calls")
    now = time.time()
    for e in entries:
        table.add_row(e.name, e.interface, e.version, e.hash[:12], e.endpoint, e.host,
                      str(e.pid), f"{now - e.started:.0f}", str(e.load.get("state", "")),
                      str(e.load.get("busy") or ""), str(e.load.get("calls", "")))
    Console(width=None if sys.stdout.isatty() else 240).print(table)


@app.command()
def keys(directory: Path = typer.Argument(..., help="where to write the key files"),
         client: list[str] = typer.Option(["client"], "--client",
                                          help="client key names to create and authorise")
         ) -> None:
    """Create CurveZMQ keys for a service and its authorised clients."""
    from broker import keys as keymod

    d = keymod.create(directory, tuple(client))
    console.print(f"keys in {d}: server.key(+_secret), "
                  + ", ".join(f"{c}.key(+_secret)" for c in client)
                  + "; authorised clients in authorized_clients/")


@app.command()
def bench(what: str = typer.Argument("rpc", help="the benchmark: rpc (round trip and "
                                                  "bandwidth per transport, against raw "
                                                  "pyzmq)"),
          out: Path = typer.Option(Path("benchmarks/results/rpc.json"), "--out",
                                   help="where to write the results (JSON)"),
          quick: bool = typer.Option(False, "--quick", help="fewer repeats")) -> None:
    """Run a benchmark and write its JSON (see benchmarks/)."""
    if what != "rpc":
        console.print(f"[red]error:[/red] unknown benchmark {what!r}: expected rpc")
        raise typer.Exit(2)
    root = Path(__file__).resolve().parent.parent
    sys.path.insert(0, str(root / "benchmarks"))
    import bench_rpc

    raise typer.Exit(bench_rpc.main(["--out", str(out)] + (["--quick"] if quick else [])))


def _load_scene(path: Path, overrides: list[str]):
    """The validated scene, its warnings printed (every command that loads a scene prints
    the same ones as `validate`); an invalid scene: its problems, one a line, and exit 2."""
    from wavecouple.scene import SceneError, load
    from wavecouple.scene_rules import warnings

    try:
        sc = load(path, overrides)
    except SceneError as e:
        console.print(f"[red]invalid scene[/red] {escape(str(e))}")
        raise typer.Exit(2) from None
    for w in warnings(sc):
        console.print(f"[yellow]warning:[/yellow] {escape(w)}")
    return sc


@app.command()
def validate(scene: Path = typer.Argument(..., help="scene file (TOML)"),
             set_: list[str] = typer.Option([], "--set", help="override KEY.SUB=VALUE")) -> None:
    """Check a scene: schema, rules between options, the resource budget and each
    component's physics checks; everything `run` would refuse."""
    sc = _load_scene(scene, set_)
    parts = [p for p in ("boussinesq", "sph") if getattr(sc, p) is not None]
    console.print(f"{scene}: valid ({' + '.join(parts)}, coupling {sc.coupling.mode})")


def _parse_connect(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        name, sep, addr = item.partition("=")
        if not sep or name not in ("wave", "sph"):
            console.print(f"[red]error:[/red] --connect {item!r}: expected wave=ADDR or sph=ADDR")
            raise typer.Exit(2)
        out[name] = addr
    return out


@app.command()
def run(scene: Path = typer.Argument(..., help="scene file (TOML); with --restart, the scene "
                                          "of the run being resumed"),
        out: Path = typer.Option(..., "--out", help="output folder: new or empty, or a run's "
                                                    "with --restart or --overwrite"),
        set_: list[str] = typer.Option([], "--set", help="override KEY.SUB=VALUE (not with "
                                                          "--restart)"),
        transport: str = typer.Option(None, "--transport",
                                      help="library | inproc | ipc | tcp (default: the scene's)"),
        connect: list[str] = typer.Option([], "--connect",
                                          help="use a running service: wave=ADDR, sph=ADDR"),
        keys: Path = typer.Option(None, "--keys", help="CurveZMQ key folder (remote services)"),
        client: str = typer.Option(None, "--client", metavar="NAME",
                                   help="the client key in --keys (default: client, or the "
                                        "folder's only client key)"),
        restart: bool = typer.Option(False, "--restart",
                                     help="resume the run in --out from its last checkpoint "
                                          "(the same scene and wavecouple version)"),
        overwrite: bool = typer.Option(False, "--overwrite",
                                       help="replace the run in --out: its files are removed "
                                            "first (other files are kept)"),
        broker: str = typer.Option(None, "--broker",
                                   help="registry address to resolve --connect NAME=@SERVICE"),
        threads: int = typer.Option(None, "--threads", min=1, metavar="N",
                                    help="numba threads of each service the run starts "
                                         "(default: NUMBA_NUM_THREADS, else the cores)"),
        sph_ranks: int = typer.Option(None, "--sph-ranks", min=1, metavar="N",
                                      help="MPI ranks of the SPH service: the scene key "
                                           "sph.ranks (--set sph.ranks=N)"),
        ) -> None:
    """Run a scene: start the services, couple them window by window, write the outputs."""
    from broker.errors import BrokerError
    from wavecouple import run as runmod

    if sph_ranks is not None:
        set_ = [*set_, f"sph.ranks={sph_ranks}"]

    if transport is not None and transport not in ("library", "inproc", "ipc", "tcp"):
        console.print(f"[red]error:[/red] --transport {transport!r}: expected library, inproc, "
                      "ipc or tcp")
        raise typer.Exit(2)
    if restart and set_:
        _error(f"--set {' '.join(set_)} with --restart: a restart continues the scene it was "
               f"started with, unchanged; to change it, run the changed scene into a new --out")
        raise typer.Exit(2)
    if client is not None and keys is None:
        _error(f"--client {client}: needs --keys DIR, the folder holding {client}.key_secret")
        raise typer.Exit(2)
    kw = dict(transport=transport, connect=_parse_connect(connect), keys=keys, client=client,
              progress=True, broker=broker,   # a bar on a terminal, else plain lines
              threads=threads)
    try:
        if restart:
            result = runmod.restart(out, _load_scene(scene, []), **kw)
        else:
            result = runmod.execute(_load_scene(scene, set_), out, overwrite=overwrite, **kw)
    except runmod.RunError as e:
        _error(e)
        raise typer.Exit(2) from None
    except OSError as e:
        _error(runmod._describe_os_error(e))
        raise typer.Exit(2) from None
    except (BrokerError, ValueError) as e:
        _error(e)
        raise typer.Exit(2) from None
    colour = {"completed": "green", "interrupted": "yellow"}.get(result.status, "red")
    reason = " ".join(result.reason.split())
    if len(reason) > 400:
        reason = reason[:400] + " ... (the whole reason is in summary.json)"
    console.print(f"[{colour}]{result.status}[/{colour}] {escape(reason)} -> {out}")
    raise typer.Exit(result.exit_code)


@app.command()
def example(name: str = typer.Argument(..., help="a shipped scene, e.g. demo, flat_bottom, "
                                                 "coastal_protection"),
            directory: Path = typer.Argument(..., metavar="DIR",
                                             help="folder to copy NAME.toml into (made if "
                                                  "needed)")) -> None:
    """Copy a scene shipped with wavecouple into DIR, to run or edit."""
    from wavecouple.api import example as copy_example

    try:
        dest = copy_example(name, directory)
    except (ValueError, OSError) as e:
        _error(e)
        raise typer.Exit(2) from None
    console.print(f"wrote {dest}; run it with: wavecouple run {dest} --out "
                  f"{directory / 'out'}")


@app.command()
def plot(run_dir: Path = typer.Argument(..., help="a run's output folder"),
         reference: Path = typer.Option(None, "--reference",
                                        help="another run's folder to overlay its gauges"),
         times: int = typer.Option(4, "--times", help="snapshot times in the flume figures"),
         ) -> None:
    """Draw the paper's figures (flume + SPH velocity, pressure, gauges) from a run."""
    from wavecouple.plots import plot_run

    data = ("gauges.csv", "boussinesq.nc", "sph/fluid.pvd")
    for flag, d in (("", run_dir), ("--reference ", reference)):
        if d is None:
            continue
        if not d.is_dir():
            _error(f"{flag}{d}: not a folder (give a run's --out folder)")
            raise typer.Exit(2)
        if not any((d / f).exists() for f in data):
            _error(f"{flag}{d}: not a run folder, nothing to plot (it has none of "
                   f"{', '.join(data)})")
            raise typer.Exit(2)
    if times < 1:
        _error(f"--times {times}: expected a whole number >= 1")
        raise typer.Exit(2)
    try:
        written = plot_run(run_dir, reference, times)
    except (OSError, ValueError, KeyError, IndexError) as e:
        what = f"{type(e).__name__}: {e}" if not isinstance(e, OSError) else \
            f"{e.filename or run_dir}: {e.strerror or e}"
        _error(f"cannot plot {run_dir}: a file there cannot be read ({what}); is the run "
               "folder damaged?")
        raise typer.Exit(2) from None
    for p in written:
        console.print(f"wrote {p}")


@app.command("plan")
def plan_cmd(scene: Path = typer.Argument(..., help="a coupled scene (TOML)"),
             margin: float = typer.Option(0.5, "--margin",
                                          help="margin seaward of a breaking or wall limit, "
                                               "in local wavelengths"),
             evanescent: float = typer.Option(0.05, "--evanescent",
                                              help="margin seaward of steep bathymetry or "
                                                   "an obstacle: where the first evanescent "
                                                   "mode has decayed to this fraction"),
             duration: float = typer.Option(None, "--duration",
                                            help="pre-run length (default: the scene's)"),
             set_: list[str] = typer.Option([], "--set", help="override KEY.SUB=VALUE")) -> None:
    """Place the SPH interface where the wave model stops being valid; estimate the cost."""
    from wavecouple.study.plan import make_plan

    try:
        p = make_plan(_load_scene(scene, set_), margin, duration, evanescent)
    except (ValueError, RuntimeError) as e:
        _error(e)
        raise typer.Exit(2) from None
    console.print(p.text())


study_app = _Typer(no_args_is_help=True, help="Studies: speed-accuracy, stability.")
app.add_typer(study_app, name="study")


class _StudyProgress:
    """One line per finished variant and, on a terminal, a bar with the count and ETA."""

    def __init__(self) -> None:
        self.bar: Any = None
        self.task: Any = None

    def start(self, total: int) -> None:
        from wavecouple import run as runmod

        if runmod.stderr_is_tty():
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self.bar = Progress("variants", BarColumn(), MofNCompleteColumn(),
                                TimeElapsedColumn(), TimeRemainingColumn(), console=console)
            self.bar.start()
            self.task = self.bar.add_task("variants", total=total)

    def __call__(self, o: Any) -> None:
        console.print(f"{o.variant.name:>28}: {o.status:<10} {o.wall_s:8.1f} s  "
                      f"{escape(o.reason[:100])}")
        if self.bar is not None:
            self.bar.advance(self.task)

    def stop(self) -> None:
        if self.bar is not None:
            self.bar.stop()
            self.bar = None


def _study_interrupted(out: Path) -> None:
    """Ctrl-C: the variants that finished are kept in ``out``; exit 130 like a run."""
    _error(f"study interrupted: the finished variants are kept in {out}; the same command "
           "resumes it")
    raise typer.Exit(130)


# where a study's variants run: the options every study command takes
StudyJobs = Annotated[int, typer.Option(
    "--jobs", help="runs at once: the embedded dask cluster's workers, or the threads of "
                   "--thread-pool (default: cores // 2)")]
StudyScheduler = Annotated[str | None, typer.Option(
    "--scheduler", help="run on an existing dask cluster: its scheduler's tcp://host:port or "
                        "scheduler file (docs/cluster.md)")]
StudyThreadPool = Annotated[bool, typer.Option(
    "--thread-pool", help="run the variants in a thread pool here, not on dask")]
StudyNumbaThreads = Annotated[int, typer.Option(
    "--numba-threads", help="NUMBA_NUM_THREADS of each variant's services")]


def _study_workers(jobs: int, scheduler: str | None, thread_pool: bool, numba_threads: int):
    """Where a study's variants run (wavecouple.study.runner.Workers), or a one-line error."""
    import os

    from wavecouple.study.runner import Workers

    if jobs and scheduler is not None:
        _error("--jobs sizes the embedded dask cluster or the thread pool; with --scheduler "
               "the cluster's workers set how many variants run at once: drop --jobs")
        raise typer.Exit(2)
    w = Workers(jobs or max(1, (os.cpu_count() or 2) // 2), scheduler, thread_pool,
                numba_threads)
    try:
        w.check()
    except ValueError as e:
        _error(e)
        raise typer.Exit(2) from None
    return w


@study_app.command("speed-accuracy")
def study_speed_accuracy(
        scene: Path = typer.Argument(..., help="a coupled scene (TOML)"),
        out: Path = typer.Option(..., "--out", help="study folder (resumes if it exists)"),
        quick: bool = typer.Option(False, "--quick",
                                   help="2x coarser dr, only until the wave has passed the "
                                        "near-shore gauges"),
        jobs: StudyJobs = 0, scheduler: StudyScheduler = None,
        thread_pool: StudyThreadPool = False, numba_threads: StudyNumbaThreads = 1,
        only: list[str] = typer.Option([], "--only",
                                       help="run just this variant (repeatable; the reference "
                                            "and completed runs are always included)"),
        set_: list[str] = typer.Option([], "--set", help="override KEY.SUB=VALUE")) -> None:
    """Run full SPH, coupled and wave-model-only variants; chart error against cost."""
    from wavecouple.study import speed_accuracy

    base = _load_scene(scene, set_)
    workers = _study_workers(jobs, scheduler, thread_pool, numba_threads)
    progress = _StudyProgress()
    try:
        rows = speed_accuracy.run(base, out, quick, workers, progress, only or None)
    except ValueError as e:
        _error(e)
        raise typer.Exit(2) from None
    except KeyboardInterrupt:
        _study_interrupted(out)
    finally:
        progress.stop()
    front = [r["name"] for r in rows if r["pareto"]]
    console.print(f"wrote {out / 'study.csv'} and {out / 'speed_accuracy.png'}; "
                  f"Pareto front: {', '.join(front) or 'empty'}")


@study_app.command("stability")
def study_stability(
        scene: Path = typer.Argument(..., help="base scene (TOML)"),
        out: Path = typer.Option(..., "--out", help="study folder (resumes if it exists)"),
        quick: bool = typer.Option(False, "--quick", help="a 3x3 / 2x2 sweep, short runs"),
        jobs: StudyJobs = 0, scheduler: StudyScheduler = None,
        thread_pool: StudyThreadPool = False, numba_threads: StudyNumbaThreads = 1,
        set_: list[str] = typer.Option([], "--set", help="override KEY.SUB=VALUE")) -> None:
    """Sweep kh x H/L (wave models) and dr x c0, window ratio (SPH); map where each fails."""
    from collections import Counter

    from wavecouple.study import stability

    base = _load_scene(scene, set_)
    workers = _study_workers(jobs, scheduler, thread_pool, numba_threads)
    progress = _StudyProgress()
    try:
        rows = stability.run(base, out, quick, workers, progress)
    except ValueError as e:
        _error(e)
        raise typer.Exit(2) from None
    except KeyboardInterrupt:
        _study_interrupted(out)
    finally:
        progress.stop()
    counts = Counter((r["model"], r["label"]) for r in rows)
    for (model, label), n in sorted(counts.items()):
        console.print(f"{model:>8} {label:<18} {n}")
    console.print(f"wrote {out / 'stability.csv'} and the maps stability_*.png")


@study_app.command("replot")
def study_replot(table: Path = typer.Argument(..., help="a study.csv or stability.csv"),
                 out: Path = typer.Argument(..., help="the chart (.png) of a study.csv; the "
                                            "folder of the stability_*.png maps"),
                 title: str = typer.Option(None, "--title", help="the speed-accuracy title")
                 ) -> None:
    """Draw a study's charts again from its stored table, without running anything."""
    from wavecouple.study import speed_accuracy, stability

    try:
        header = table.read_text().split("\n", 1)[0].split(",")
    except OSError as e:
        _error(f"{table}: {e.strerror or e}")
        raise typer.Exit(2) from None
    if "error_eta_nrms" in header:
        written = [speed_accuracy.replot(table, out, title)]
    elif "label" in header:
        out.mkdir(parents=True, exist_ok=True)
        written = stability.maps(stability.read_rows(table), out)
    else:
        _error(f"{table}: neither a study.csv nor a stability.csv (header {','.join(header)})")
        raise typer.Exit(2)
    for p in written:
        console.print(f"wrote {p}")


def main() -> None:  # pragma: no cover
    app()
