"""Run outputs: the files ``wavecouple run SCENE --out DIR`` writes in DIR, flushed at every
exchange window.

- gauges.csv            ``t,<gauge names>``, eta in m, one row per window, flushed each row;
                        before the column names, comment lines starting with ``#`` give each
                        column's units, x and the model that measured it (``# units,s,m,..``,
                        ``# x_m,,..``, ``# model,,..``); ``pandas.read_csv(f, comment="#")``
                        and ``wavecouple.plots.read_gauges`` skip them.
- gauges.nc             the same as a CF-1.8 discrete sampling geometry (featureType =
                        timeSeries, orthogonal array: eta(station, t), station_name with
                        cf_role = timeseries_id, x, model), written from gauges.csv when the
                        run ends (completed, failed or interrupted).
- probes.csv, probes.nc SPH pressure in Pa at the [[probes]] points (x, z), the same way
                        (scenes with probes only).
- boussinesq.nc         eta(t, x), u(t, x), depth(x): CF-1.8, NetCDF-3 (64-bit offset) with an
                        unlimited time dimension, synced after each record, so a crash leaves
                        a valid file up to the last snapshot (an HDF5-based NetCDF-4 file can
                        be left unreadable by a crash mid-write). Read it with xarray.
  Times in the NetCDF files are in TIME_UNITS: the model's t = 0 is the reference date
  1970-01-01 00:00:00 (CF requires one; a simulated flume has no calendar date), so
  ``xr.open_dataset(f)`` decodes them to datetimes and ``decode_times=False`` keeps
  seconds. Global attributes (``provenance``): title, source (model and version),
  history, scene_sha256 (of scene.resolved.toml's scene part), Conventions.
- sph/fluid.pvd + sph/fluid_NNNNN.vtu   fluid and buffer particle snapshots (meshio),
- sph/walls.pvd + sph/walls_NNNNN.vtu   the wall particles at the same times, kind = wall;
                        point arrays of both (id, mass, h, kind codes, float32 or
                        output.precision = "float64"): docs/scenes.md, "Particle files".
- sph/walls.vtu         the wall outline (line cells), once.
- summary.json          status, timings, counts; rewritten atomically.
- scene.resolved.toml   the exact scene that ran, every key with the value used (defaults
                        included), then a commented block of the values the models derived
                        at setup (grid spacing, smoothing length, time step limit, ...).
"""

from __future__ import annotations

import csv
import errno
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from components.sph import vtk_io


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)                 # no half-written .tmp left behind
        raise


TIME_UNITS = "seconds since 1970-01-01 00:00:00"
CONVENTIONS = "CF-1.8"
DERIVED_MARK = "# derived by the models at setup"


def provenance(scene_sha256: str, scene: Any) -> dict[str, str]:
    """Global attributes of every NetCDF file of a run: which model (and version) made it,
    when, and the sha256 of the scene that ran (of its resolved TOML, scene.resolved.toml
    without the derived block; summary.json and the checkpoint carry the same)."""
    import datetime

    import wavecouple

    models = []
    if scene.boussinesq is not None:
        models.append(f"1-D Boussinesq-type wave model ({scene.boussinesq.model})")
    if scene.sph is not None:
        models.append("2-D weakly compressible SPH")
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    return {
        "Conventions": CONVENTIONS,
        "source": f"wavecouple {wavecouple.__version__}: " + " + ".join(models)
        + f", coupling {scene.coupling.mode}",
        "history": f"{now} wavecouple {wavecouple.__version__} run of scene "
                   f"{scene.scene.name!r}",
        "scene_name": scene.scene.name,
        "scene_sha256": scene_sha256,
        "references": "Kassiotis, Ferrand, Violeau, Rogers, Stansby, Benoit (2011), Coupling "
                      "SPH with a 1-D Boussinesq-type wave model",
    }


@dataclass(frozen=True)
class Station:
    """One column of gauges.csv / probes.csv: where it is and which model measures it."""

    name: str
    x: float
    model: str                      # "boussinesq" or "sph"
    z: float | None = None


@dataclass(frozen=True)
class Quantity:
    name: str
    units: str
    standard_name: str
    long_name: str


ETA = Quantity("eta", "m", "sea_surface_height_above_mean_sea_level",
               "free-surface elevation")
PRESSURE = Quantity("pressure", "Pa", "sea_water_pressure", "SPH pressure")


def gauge_stations(scene: Any, settings: Any) -> list[Station]:
    """The scene's gauges with the model that measures each (CouplingSettings' split)."""
    model = {n: "boussinesq" for n, _ in settings.wave_gauges}
    model.update({n: "sph" for n, _ in settings.sph_gauges})
    return [Station(g.name, float(g.x), model[g.name]) for g in scene.gauges]


def probe_stations(scene: Any) -> list[Station]:
    return [Station(p.name, float(p.x), "sph", float(p.z)) for p in scene.probes]


def _header(quantity: Quantity, stations: list[Station]) -> list[list[str]]:
    """The comment rows of a gauge file (without their leading '# ')."""
    rows = [[f"wavecouple {quantity.long_name} ({quantity.standard_name}) at fixed points; "
             "one row per exchange window; t in s from the run's t = 0"],
            ["units", "s", *[quantity.units] * len(stations)],
            ["x_m", "", *[repr(float(s.x)) for s in stations]]]
    if any(s.z is not None for s in stations):
        rows.append(["z_m", "", *["" if s.z is None else repr(float(s.z)) for s in stations]])
    rows.append(["model", "", *[s.model for s in stations]])
    return rows


def read_table(path: Path) -> tuple[list[str], dict[str, list[str]], np.ndarray]:
    """A gauge file: (column names, header rows by key, data as a (rows, columns) array);
    rows cut short by a crash mid-write are dropped."""
    names: list[str] = []
    meta: dict[str, list[str]] = {}
    data = []
    with path.open(newline="") as f:
        for row in csv.reader(f):
            if not row:
                continue
            if row[0].startswith("#"):
                key = row[0].lstrip("#").strip()
                if len(row) > 1:
                    meta[key] = row[1:]
            elif not names:
                names = row
            elif len(row) == len(names):
                try:
                    data.append([float(v) for v in row])
                except ValueError:
                    continue
    if not names:
        raise ValueError(f"{path}: no column names (not a gauge file)")
    return names, meta, np.array(data, dtype=float).reshape(-1, len(names))


class GaugeWriter:
    """gauges.csv (or probes.csv): a header of comment rows (units, x, model), the column
    names, then one row per window, flushed each row; ``close`` also writes the CF
    timeSeries file ``nc_path`` from it (when given)."""

    def __init__(self, path: Path, names: list[str], append_after: float | None = None, *,
                 stations: list[Station] | None = None, quantity: Quantity = ETA,
                 nc_path: Path | None = None, attrs: dict[str, str] | None = None):
        if stations is not None and [s.name for s in stations] != list(names):
            raise ValueError(f"{path.name}: stations {[s.name for s in stations]} do not "
                             f"match the columns {names}")
        self.path, self.names = path, names
        self.stations, self.quantity = stations, quantity
        self.nc_path, self.attrs = nc_path, attrs or {}
        if append_after is not None and path.exists():
            lines = path.read_text().splitlines(keepends=True)
            keep, seen_names = [], False
            for line in lines:
                if line.startswith("#") or not seen_names:
                    seen_names = seen_names or not line.startswith("#")
                    keep.append(line)
                    continue
                first = line.split(",", 1)[0]
                try:
                    if float(first) <= append_after + 1e-9 and line.endswith("\n"):
                        keep.append(line)
                except ValueError:
                    pass
            _atomic_write(path, "".join(keep))
            self._f = path.open("a", newline="")
        else:
            self._f = path.open("w", newline="")
            if stations is not None:      # names and models hold no commas (NAME_PATTERN)
                for row in _header(quantity, stations):
                    self._f.write("# " + ",".join(row) + "\n")
            self._f.write(",".join(["t", *names]) + "\n")
        self._f.flush()

    def write(self, t: float, values: dict[str, float]) -> None:
        row = [repr(float(t))] + [repr(float(values.get(n, np.nan))) for n in self.names]
        self._f.write(",".join(row) + "\n")
        self._f.flush()

    def close(self) -> None:
        self._f.close()
        if self.nc_path is not None and self.stations is not None:
            _, _, data = read_table(self.path)
            write_timeseries(self.nc_path, data[:, 0], data[:, 1:].T, self.stations,
                             self.quantity, self.attrs)


def write_timeseries(path: Path, t: np.ndarray, values: np.ndarray, stations: list[Station],
                     quantity: Quantity, attrs: dict[str, str]) -> None:
    """A CF-1.8 discrete sampling geometry file, featureType timeSeries, orthogonal
    multidimensional representation (CF 9.3.1): ``quantity(station, t)`` with t(t),
    station_name(station) as the timeseries_id, x(station) (and z) as its position and
    model(station) naming the model that measured it. Written whole, then renamed."""
    import netCDF4

    tmp = path.with_name(path.name + ".tmp")
    ds = netCDF4.Dataset(tmp, "w", format="NETCDF3_64BIT_OFFSET")
    try:
        ds.setncatts({**attrs, "Conventions": CONVENTIONS, "featureType": "timeSeries",
                      "title": f"wavecouple {quantity.long_name} at fixed points"})
        n = len(stations)
        width = max([len(s.name) for s in stations] + [len(s.model) for s in stations] + [1])
        ds.createDimension("station", n)
        ds.createDimension("t", t.size)
        ds.createDimension("name_strlen", width)
        vn = ds.createVariable("station_name", "S1", ("station", "name_strlen"))
        vn.cf_role, vn.long_name = "timeseries_id", "gauge name (column of the csv file)"
        vn[:] = netCDF4.stringtochar(np.array([s.name for s in stations], dtype=f"S{width}"))
        vn._Encoding = "utf-8"                  # readers decode the chars to str
        vm = ds.createVariable("model", "S1", ("station", "name_strlen"))
        vm.long_name = "model that measured the value: boussinesq (the wave model) or sph"
        vm[:] = netCDF4.stringtochar(np.array([s.model for s in stations], dtype=f"S{width}"))
        vm._Encoding = "utf-8"
        vx = ds.createVariable("x", "f8", ("station",))
        vx.units, vx.long_name, vx.axis = "m", "along-flume coordinate of the station", "X"
        vx[:] = [s.x for s in stations]
        coords = "x station_name model"
        if any(s.z is not None for s in stations):
            vz = ds.createVariable("z", "f8", ("station",))
            vz.units, vz.positive, vz.axis = "m", "up", "Z"
            vz.long_name = "height of the station above still water"
            vz[:] = [np.nan if s.z is None else s.z for s in stations]
            coords = "x z station_name model"
        vt = ds.createVariable("t", "f8", ("t",))
        _time_attrs(vt)
        vt[:] = t
        vq = ds.createVariable(quantity.name, "f8", ("station", "t"), fill_value=np.nan)
        vq.units, vq.standard_name = quantity.units, quantity.standard_name
        vq.long_name, vq.coordinates = quantity.long_name, coords
        vq[:] = values.reshape(n, t.size)
    finally:
        _close(ds)
    os.replace(tmp, path)


def _close(ds: Any) -> None:
    """Close a netCDF4 Dataset. One whose close failed (a full disk) is kept alive: its
    libnetcdf handle is gone, and netCDF4 would close it again when it is freed, which
    crashes the process (netCDF4 1.7)."""
    try:
        ds.close()
    except BaseException:
        import ctypes

        ctypes.pythonapi.Py_IncRef(ctypes.py_object(ds))     # never freed
        raise


def _time_attrs(v: Any) -> None:
    v.units, v.standard_name, v.long_name = TIME_UNITS, "time", "model time"
    v.calendar, v.axis = "standard", "T"


class FieldWriter:
    """eta(t, x) and u(t, x) of the wave model, appended record by record, with the
    still-water depth(x) and the run's provenance attributes."""

    def __init__(self, path: Path, x: np.ndarray, append_after: float | None = None, *,
                 depth: np.ndarray | None = None, attrs: dict[str, str] | None = None):
        import netCDF4

        self.path = path
        if append_after is not None and path.exists():
            self.ds = netCDF4.Dataset(path, "a")
            t = self.ds["t"][:]
            self.n = int(np.searchsorted(t, append_after + 1e-9))
            return
        ds = netCDF4.Dataset(path, "w", format="NETCDF3_64BIT_OFFSET")
        ds.setncatts({**(attrs or {}), "Conventions": CONVENTIONS,
                      "title": "wavecouple wave-model fields"})
        ds.createDimension("t", None)
        ds.createDimension("x", x.size)
        vt = ds.createVariable("t", "f8", ("t",))
        _time_attrs(vt)
        vx = ds.createVariable("x", "f8", ("x",))
        vx.units, vx.long_name, vx.axis = "m", "along-flume coordinate", "X"
        vx[:] = x
        if depth is not None:
            vd = ds.createVariable("depth", "f8", ("x",))
            vd.units, vd.standard_name = "m", "sea_floor_depth_below_mean_sea_level"
            vd.long_name = "still-water depth (bathymetry) on the wave model's grid"
            vd[:] = depth
        ve = ds.createVariable("eta", "f8", ("t", "x"))
        ve.units, ve.standard_name = "m", "sea_surface_height_above_mean_sea_level"
        ve.long_name = "free-surface elevation"
        vu = ds.createVariable("u", "f8", ("t", "x"))
        vu.units, vu.long_name = "m s-1", "horizontal velocity at the reference level z_alpha"
        ds.sync()
        self.ds, self.n = ds, 0

    def write(self, fields: Any) -> None:
        i = self.n
        self.ds["t"][i] = fields.t
        self.ds["eta"][i, :] = fields.eta
        self.ds["u"][i, :] = fields.u
        self.n += 1
        self.ds.sync()

    def close(self) -> None:
        _close(self.ds)


class _Series:
    """One particle series NAME.pvd + NAME_NNNNN.vtu; on a restart, the entries up to
    ``resume_after`` are kept and numbering goes on after them."""

    def __init__(self, directory: Path, name: str, resume_after: float | None) -> None:
        self.dir, self.name = directory, name
        self.pvd = vtk_io.PvdSeries(directory / f"{name}.pvd")
        if resume_after is not None and self.pvd.path.exists():
            import re

            for t, f in re.findall(r'timestep="([^"]+)"[^>]*file="([^"]+)"',
                                   self.pvd.path.read_text()):
                if float(t) <= resume_after + 1e-9:
                    self.pvd.entries.append((float(t), f))
        self.index = len(self.pvd.entries)

    def write(self, t: float, p: Any, h: float | None, dtype: type) -> None:
        """One frame; a failed write (a full disk) removes the frame's file and leaves the
        .pvd listing the frames before it."""
        path = self.dir / f"{self.name}_{self.index:05d}.vtu"
        try:
            vtk_io.write_points(path, p.x, p.z, vtk_io.particle_point_data(
                p.u, p.w, p.pressure, p.density, p.kind, p.extra, ids=p.id, mass=p.mass, h=h,
                dtype=dtype), dtype=dtype)
            self.pvd.add(t, path)
        except BaseException:
            if self.pvd.entries and self.pvd.entries[-1][1] == path.name:
                self.pvd.entries.pop()
            path.unlink(missing_ok=True)
            self.pvd.path.with_suffix(".pvd.tmp").unlink(missing_ok=True)
            raise
        self.index += 1

    def drop_last(self) -> None:
        """Remove the last frame (its file and its .pvd entry)."""
        if self.pvd.entries:
            _, name = self.pvd.entries.pop()
            self.pvd.write()
            (self.dir / name).unlink(missing_ok=True)
            self.index -= 1


class ParticleWriter:
    """sph/fluid.pvd (fluid and buffer particles) and sph/walls.pvd (wall particles), one
    frame each per snapshot at the same times; sph/walls.vtu, the wall outline, once.
    Point arrays (docs/scenes.md, "Particle files"): velocity, pressure, density, kind, id,
    mass, h and the model's extra fields; floats in ``precision`` ("float32" or
    "float64"); ``h`` is the domain's smoothing length (DomainInfo.h), or each particle's
    where the snapshot carries its own (``extra["h"]``: a [[sph.refine]] zone's particles
    have theirs)."""

    def __init__(self, directory: Path, resume_after: float | None = None, *,
                 precision: str = "float32", h: float | None = None):
        if precision not in vtk_io.PRECISIONS:
            raise ValueError(f"output.precision {precision!r}: expected "
                             f"{' or '.join(vtk_io.PRECISIONS)}")
        self.dir = directory
        self.dir.mkdir(parents=True, exist_ok=True)
        self.dtype, self.h = vtk_io.PRECISIONS[precision], h
        self.fluid = _Series(self.dir, "fluid", resume_after)
        self.wall = _Series(self.dir, "walls", resume_after)

    def walls(self, walls: Any) -> None:
        vtk_io.write_segments(self.dir / "walls.vtu", walls.vertices, walls.segments)

    def write(self, p: Any, wall_particles: Any = None) -> None:
        """One frame of ``p`` (and of ``wall_particles``, at p's time); if the wall frame
        cannot be written, the fluid frame is taken back, so both series end at one time."""
        self.fluid.write(p.t, p, self.h, self.dtype)
        if wall_particles is not None:
            try:
                self.wall.write(p.t, wall_particles, self.h, self.dtype)
            except BaseException:
                self.fluid.drop_last()
                raise


class Summary:
    """summary.json, rewritten atomically (at most every ``every_s`` s, and at the end).
    On a full disk a periodic rewrite is skipped (the last copy stays whole; the run fails
    on the output file that found the disk full) and the forced one at the end writes the
    compact form in place."""

    def __init__(self, path: Path, base: dict[str, Any], every_s: float = 1.0):
        self.path, self.data, self.every_s = path, dict(base), every_s
        self._last = 0.0
        self.write(force=True)

    def update(self, force: bool = False, **kw: Any) -> None:
        """Set fields and write (when ``every_s`` has passed, or ``force``)."""
        self.data.update(kw)
        self.write(force)

    def write(self, force: bool = False) -> None:
        now = time.monotonic()
        if force or now - self._last >= self.every_s:
            text = json.dumps(self.data, indent=1, default=_json_default)
            try:
                _atomic_write(self.path, text)
            except OSError as e:
                full = e.errno in (errno.ENOSPC, errno.EDQUOT)
                if full and not force:
                    self._last = now   # the last copy stays; the run's files name the disk
                    return
                if not full:
                    if e.filename is None:      # a write's error names no file
                        raise OSError(e.errno, e.strerror or str(e), str(self.path)) from e
                    raise
                self._write_in_place()
            self._last = now

    # what a full disk's summary.json keeps: how the run ended and how far it got
    COMPACT = ("status", "reason", "scene", "scene_sha256", "mode", "transport", "wall_time_s",
               "sim_time_s", "exchange_windows", "bsq_steps", "sph_steps", "restarts",
               "versions")

    def _write_in_place(self) -> None:
        """A full disk has no room for a second copy: the COMPACT keys overwrite the file
        within the bytes it already has (no new blocks), the reason shortened to fit;
        OSError if even that does not fit, leaving the file as it was."""
        room = self.path.stat().st_size if self.path.exists() else 0
        data = {k: self.data[k] for k in self.COMPACT if k in self.data}
        text = json.dumps(data, default=_json_default)
        excess = len(text.encode()) - room
        if excess > 0 and isinstance(data.get("reason"), str):
            data["reason"] = data["reason"][:max(0, len(data["reason"]) - excess - 4)] + " ..."
            text = json.dumps(data, default=_json_default)
        if len(text.encode()) > room:
            raise OSError(errno.ENOSPC, "No space left on device (not even for the status)",
                          str(self.path))
        with self.path.open("r+b") as f:
            f.write(text.encode())
            f.truncate()


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_scene(path: Path, text: str) -> None:
    _atomic_write(path, text)


def derived_values(settings: Any, grid: Any, domain: Any) -> dict[str, Any]:
    """The values the run used that no scene key sets: derived by the coupler from the
    scene and by the models at setup (GridInfo, DomainInfo)."""
    d: dict[str, Any] = {"coupling.window_s": settings.window,
                         "coupling.n_windows": settings.n_windows,
                         "coupling.still_eta_m": settings.still_eta,
                         "coupling.still_u_m_s": settings.still_u,
                         "gauges.boussinesq": [n for n, _ in settings.wave_gauges],
                         "gauges.sph": [n for n, _ in settings.sph_gauges]}
    if grid is not None:
        x = np.asarray(grid.x, dtype=float)
        d.update({"boussinesq.dx_m": float(x[1] - x[0]) if x.size > 1 else 0.0,
                  "boussinesq.dt_s": float(grid.dt), "boussinesq.model": grid.model,
                  "boussinesq.left": grid.left, "boussinesq.right": grid.right,
                  "boussinesq.z_alpha_m": [float(np.min(grid.z_alpha)),
                                           float(np.max(grid.z_alpha))]})
    if domain is not None:
        d.update({"sph.h_m": float(domain.h), "sph.dt_max_s": float(domain.dt_max),
                  "sph.n_particles": int(domain.n_particles),
                  "sph.interface_x_m": float(domain.interface_x)})
    return d


def append_derived(path: Path, derived: dict[str, Any]) -> None:
    """Add the derived values to scene.resolved.toml as comment lines, replacing an
    earlier block (a restart), so that the file still parses as the scene that ran."""
    text = path.read_text(encoding="utf-8")
    text = text.split(DERIVED_MARK, 1)[0].rstrip("\n") + "\n\n"
    lines = [DERIVED_MARK + " (not scene keys; units in the names):"]
    lines += [f"#   {k} = {json.dumps(v, default=_json_default)}" for k, v in derived.items()]
    _atomic_write(path, text + "\n".join(lines) + "\n")
