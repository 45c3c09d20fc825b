"""`wavecouple study speed-accuracy SCENE --out DIR`: error against cost for one scene.

Runs the variants of :mod:`wavecouple.study.variants`, measures each one's error at the
near-shore gauges (those the base scene measures in SPH) against the reference (the first
variant: full SPH at the finest dr), and writes ``study.csv`` and ``speed_accuracy.png``
(error against CPU time, log-log, one marker per family, the Pareto front drawn).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from wavecouple.run import split_gauges
from wavecouple.scene import Scene
from wavecouple.scene_rules import interface_x
from wavecouple.study import metrics, runner, variants
from wavecouple.study.pareto import pareto_front

MARKERS = {"full-sph": "s", "coupled": "o", "bsq": "^"}
COLORS = {"full-sph": "tab:blue", "coupled": "tab:orange", "bsq": "tab:green"}
# The second reference: the dispersive wave model alone, with the scene's wall. Where the
# scene stays inside its validity (no breaking, no structure: seed case A) it is the more
# accurate of the two at affordable SPH resolution; near breaking or blocks it is not.
WAVE_REFERENCE = "bsq-nwogu"


def rows_for(outcomes: list[runner.Outcome], gauges: list[str], t_from: float,
             probes: list[tuple[str, float]] = (), rho0: float = 1000.0, g: float = 9.81,
             ) -> list[dict[str, Any]]:
    ref = outcomes[0]
    wave_ref = next((o for o in outcomes if o.variant.name == WAVE_REFERENCE), None)
    rows = []
    for o in outcomes:
        v = o.variant
        err = perr = err_w = math.nan
        if o.status == "completed" and ref.status == "completed":
            err = metrics.gauge_error(o.out, ref.out, gauges, t_from)
            if probes:
                perr = metrics.probe_error(o.out, ref.out, list(probes), rho0, g, t_from)
        if o.status == "completed" and wave_ref is not None and wave_ref.status == "completed":
            err_w = metrics.gauge_error(o.out, wave_ref.out, gauges, t_from)
        parts = o.summary.get("sph_particles") or {}
        rows.append({"name": v.name, "family": v.family, "mode": v.mode, "model": v.model,
                     "dr": v.dr if v.dr is not None else "",
                     "sph_length_m": round(v.sph_length, 4) if v.sph_length else "",
                     "status": o.status, "reason": o.reason.replace("\n", " ")[:300],
                     "wall_s": round(o.wall_s, 3), "cpu_s": round(o.cpu_s, 3),
                     "peak_rss_mb": round(o.peak_rss_mb, 1),
                     "particles_max": parts.get("max") or "",
                     "sph_steps": o.summary.get("sph_steps", ""),
                     "bsq_steps": o.summary.get("bsq_steps", ""),
                     "error_eta_nrms": err, "error_pressure_nrms": perr,
                     "error_eta_nrms_vs_nwogu": err_w, "reference": o is ref})
    front = pareto_front([r["cpu_s"] if not r["reference"] else math.nan for r in rows],
                         [r["error_eta_nrms"] for r in rows])
    for i, r in enumerate(rows):
        r["pareto"] = i in front
    return rows


# Order of convergence assumed for the full-SPH reference's own error (WCSPH with
# artificial viscosity: first order at best in practice; p = 1 gives the widest estimate).
REFERENCE_ORDER = 1.0


def reference_uncertainty(rows: list[dict[str, Any]]) -> float:
    """The full-SPH reference's own error, estimated from its run at twice the dr:
    e(2 dr) / (2^p - 1) with p = REFERENCE_ORDER (Richardson); NaN without that run."""
    coarse = next((r for r in rows if r["name"] == "full-sph-2dr"), None)
    if coarse is None or coarse["status"] != "completed":
        return math.nan
    return float(coarse["error_eta_nrms"]) / (2.0 ** REFERENCE_ORDER - 1.0)


# What the parts of a variant's name mean (wavecouple/study/variants.py), for the chart's key.
NAME_PARTS = (
    ("full-sph-ref", "SPH from 0.75 wavelength past the wave source to the end of the flume, "
                     "at the study's dr: the reference"),
    ("full-sph-2dr", "the same at twice that dr; its error e gives the reference's own, "
                     "e / (2^p - 1) with p = 1 (the shaded band)"),
    ("one-way / two-way / implicit", "coupling mode: SPH driven by the wave model; SPH feeds "
                                     "back; iterated within each window"),
    ("L0 / L1 / plan", "interface at the scene's own position / one wavelength seaward of it / "
                       "where `wavecouple plan` puts it"),
    ("dr1 / dr2", "SPH at the study's dr (the scene's, x2 with --quick) / at twice that"),
    ("bsq-<model>", "the wave model alone over the whole flume (nwogu, fnl, nlsw, linear)"),
)


def read_rows(path: Path) -> list[dict[str, Any]]:
    """The rows of a study.csv, numbers as floats (NaN where empty), flags as bools."""
    import csv

    def num(v: str) -> float:
        try:
            return float(v)
        except ValueError:
            return math.nan

    rows = []
    with Path(path).open(newline="") as f:
        for r in csv.DictReader(f):
            row: dict[str, Any] = dict(r)
            for k in ("wall_s", "cpu_s", "error_eta_nrms", "error_pressure_nrms",
                      "error_eta_nrms_vs_nwogu"):
                row[k] = num(r.get(k, ""))
            for k in ("reference", "pareto"):
                row[k] = r.get(k) == "True"
            rows.append(row)
    return rows


def replot(csv_path: Path, png: Path, title: str | None = None) -> Path:
    """Draw ``speed_accuracy.png`` again from a stored study.csv (no run needed)."""
    rows = read_rows(csv_path)
    chart(rows, Path(png), title or f"{Path(csv_path).stem}: error against CPU time")
    return Path(png)


def _place_labels(ax, pts: list[tuple[float, float, str]], avoid: list) -> None:
    """Short labels beside their markers, each at the first of a few offsets where it
    overlaps no other label or marker (display coordinates)."""
    from matplotlib.transforms import Bbox

    fig = ax.figure
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    marks = [ax.transData.transform((x, y)) for x, y, _ in pts]
    boxes = [Bbox.from_extents(mx - 6, my - 6, mx + 6, my + 6) for mx, my in marks] + avoid
    offsets = [(6, 4), (6, -12), (-14, 4), (-14, -12), (6, 13), (-14, 13), (6, -21),
               (-14, -21), (15, -4), (-23, -4)]
    for x, y, text in pts:
        best, best_hits = None, None
        for dx, dy in offsets:
            a = ax.annotate(text, (x, y), xytext=(dx, dy), textcoords="offset points",
                            fontsize=8, fontweight="bold")
            bb = a.get_window_extent(renderer).expanded(1.1, 1.2)
            inside = ax.bbox.containsx(bb.x0) and ax.bbox.containsx(bb.x1) \
                and ax.bbox.containsy(bb.y0) and ax.bbox.containsy(bb.y1)
            hits = sum(bb.overlaps(b) for b in boxes) + (0 if inside else 5)
            if best_hits is None or hits < best_hits:
                if best is not None:
                    best[0].remove()
                best, best_hits = (a, bb), hits
            else:
                a.remove()
            if hits == 0:
                break
        boxes.append(best[1])


def chart(rows: list[dict[str, Any]], path: Path, title: str) -> None:
    """Error against CPU time (user + system of each variant's processes; wall time on a
    shared machine measures the neighbours too): against full SPH (left, with the Pareto
    front) and against the wave model alone (right). Markers carry numbers; the key on the
    right names each number's variant and what the parts of the names mean."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    code = {r["name"]: str(i + 1) for i, r in enumerate(rows)}
    fig = plt.figure(figsize=(16, 6.4), layout="constrained")
    grid = fig.add_gridspec(1, 3, width_ratios=[1, 1, 0.85])
    axes = [fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])]
    key_ax = fig.add_subplot(grid[0, 2])
    panels = (("error_eta_nrms", "against the full-SPH reference", True),
              ("error_eta_nrms_vs_nwogu", f"against the wave model alone ({WAVE_REFERENCE})",
               False))
    for ax, (key, what, front_too) in zip(axes, panels, strict=True):
        placed = []
        for fam, marker in MARKERS.items():
            pts = [r for r in rows if r["family"] == fam
                   and (not r["reference"] or not front_too)
                   and math.isfinite(r[key]) and r[key] > 0 and math.isfinite(r["cpu_s"])]
            if pts:
                ax.scatter([r["cpu_s"] for r in pts], [r[key] for r in pts], marker=marker,
                           s=55, label=fam, zorder=3, color=COLORS[fam])
                placed += [(r["cpu_s"], r[key], code[r["name"]]) for r in pts]
        done = [r for r in rows if not r["reference"] and math.isfinite(r["cpu_s"])]
        front = [done[i] for i in pareto_front([r["cpu_s"] for r in done],
                                               [r["error_eta_nrms"] for r in done])]
        front.sort(key=lambda r: r["cpu_s"])
        if front_too and front:
            ax.plot([r["cpu_s"] for r in front], [r[key] for r in front], "k--", lw=1,
                    label="Pareto front (lowest error for its CPU time)", zorder=2)
        ref = next((r for r in rows if r["reference"]), None)
        avoid = []
        if ref is not None and ref["status"] == "completed" and front_too:
            ax.axvline(ref["cpu_s"], color="0.5", lw=0.8, ls=":")
            avoid.append(ax.text(ref["cpu_s"], 0.03, f" {code[ref['name']]}: reference (full SPH)",
                    rotation=90, fontsize=8, va="bottom", color="0.35",
                    transform=ax.get_xaxis_transform()))
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU time of the run (s, user + system, log scale)")
        ax.set_ylabel("normalised RMS error of $\\eta$ at the near-shore gauges")
        ax.set_title(what, fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.margins(0.12)
        u_ref = reference_uncertainty(rows)
        if front_too and math.isfinite(u_ref) and u_ref > 0:
            lo, hi = ax.get_ylim()
            ax.axhspan(lo, u_ref, color="tab:blue", alpha=0.08, zorder=0,
                       label=f"the reference's own error, estimated ({u_ref:.2g}): "
                             "errors inside cannot be told apart")
            ax.axhline(u_ref, color="tab:blue", lw=0.8, alpha=0.5, zorder=1)
            ax.set_ylim(lo, max(hi, 1.3 * u_ref))
        elif front_too:
            coarse = next((r for r in rows if r["name"] == "full-sph-2dr"), None)
            why = "no full-sph-2dr run" if coarse is None else f"full-sph-2dr {coarse['status']}"
            avoid.append(ax.text(0.02, 0.02, f"the reference's own error: unknown ({why})",
                                 fontsize=8, color="0.35", transform=ax.transAxes))
        from matplotlib.ticker import FormatStrFormatter

        ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
        ax.yaxis.set_minor_formatter(FormatStrFormatter("%g"))
        ax.xaxis.set_major_formatter(FormatStrFormatter("%g"))
        ax.tick_params(axis="y", which="minor", labelsize=7)
        fig.canvas.draw()
        _place_labels(ax, placed, [a.get_window_extent() for a in avoid])
    key_ax.axis("off")
    found: dict[str, Any] = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            found.setdefault(lab, h)
    labels = [k for k in [*MARKERS, *found] if k in found]
    labels = list(dict.fromkeys(labels))
    handles = [found[k] for k in labels]
    key_ax.legend(handles, labels, loc="center left", fontsize=8, frameon=False,
                  bbox_to_anchor=(0.0, 0.5))
    lines = []
    for r in rows:
        if r["status"] == "completed" and math.isfinite(r["cpu_s"]):
            lines.append(f"{code[r['name']]:>2}  {r['name']}")
        else:
            lines.append(f"{code[r['name']]:>2}  {r['name']}: {r['status']}, not drawn")
    key_ax.text(0.0, 1.0, "\n".join(lines), va="top", ha="left", family="monospace",
                fontsize=8, transform=key_ax.transAxes)
    import textwrap

    parts = "\n".join(textwrap.fill(f"{k}: {v}", 62, subsequent_indent="    ")
                      for k, v in NAME_PARTS)
    key_ax.text(0.0, 0.0, "Variant names\n" + parts, va="bottom", ha="left", fontsize=7.5,
                transform=key_ax.transAxes, linespacing=1.25)
    fig.suptitle(title, fontsize=11)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def gauge_chart(rows: list[dict[str, Any]], root: Path, gauges: list[str], path: Path,
                most: int = 5) -> None:
    """The near-shore gauges of the reference, the wave model alone and the best coupled
    variants (lowest error first), so the errors in study.csv can be looked at."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from wavecouple.plots import read_gauges

    done = [r for r in rows if r["status"] == "completed"]
    coupled = sorted((r for r in done if r["family"] == "coupled"
                      and math.isfinite(r["error_eta_nrms"])), key=lambda r: r["error_eta_nrms"])
    pick = [r for r in done if r["reference"] or r["name"] == WAVE_REFERENCE]
    pick += coupled[:max(most - len(pick), 0)]
    if not gauges or not pick:
        return
    fig, axes = plt.subplots(len(gauges), 1, figsize=(11, 2.4 * len(gauges)), sharex=True,
                             sharey=True, squeeze=False, layout="constrained")
    for ax, g in zip(axes[:, 0], gauges, strict=True):
        for r in pick:
            t, data = read_gauges(root / "runs" / r["name"] / "gauges.csv")
            if g in data:
                ax.plot(t, data[g], lw=1.6 if r["reference"] else 1.0, label=r["name"],
                        color="k" if r["reference"] else None)
        ax.set_ylabel(f"{g}: $\\eta$ (m)")
        ax.ticklabel_format(axis="y", style="plain", useOffset=False)   # no 1e-5 offsets
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=len(pick))
    axes[-1, 0].set_xlabel("t (s)")
    fig.suptitle("free-surface elevation at the near-shore gauges (one $\\eta$ scale for all)",
                 fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def planned_variant(base: Scene, vs: list[variants.Variant], quick: bool
                    ) -> variants.Variant | None:
    """One-way coupling with the interface where `wavecouple plan` puts it (None when that
    is the base scene's own interface, within a wave-model cell)."""
    from wavecouple.study.plan import make_plan

    assert base.sph is not None and base.boussinesq is not None
    plan = make_plan(base)
    xi = interface_x(base)
    hand = next(v for v in vs if v.name == "one-way-L0-dr1")     # the base's interface
    b = hand.scene["boussinesq"]
    if abs(plan.interface_x - xi) <= (b["x1"] - b["x0"]) / max(b["nx"] - 1, 1):
        return None
    dr = base.sph.dr * (2 if quick else 1)
    v = variants.coupled(base, "one-way", plan.interface_x, dr, "one-way-plan-dr1", True)
    v.scene["scene"]["duration"] = hand.scene["scene"]["duration"]
    return v


def run(base: Scene, out: Path, quick: bool, jobs: int, progress=None,
        only: list[str] | None = None) -> list[dict[str, Any]]:
    """Run the study (``only``: run just these variants, besides the reference and those
    already completed in ``out``; the rest are left out of the table)."""
    vs = variants.speed_accuracy(base, quick)
    planned = planned_variant(base, vs, quick)
    if planned is not None:
        vs.insert(6, planned)                   # beside the hand-placed one-way variants
    if only:
        unknown = sorted(set(only) - {v.name for v in vs})
        if unknown:
            raise ValueError(f"--only: no variant named {', '.join(unknown)} (variants: "
                             f"{', '.join(v.name for v in vs)})")
        vs = [v for i, v in enumerate(vs) if i == 0 or v.name in only or runner.is_done(v, out)]
    outcomes = runner.run_all(vs, out, jobs, progress)
    _, sph_gauges = split_gauges(base)
    names = [n for n, _ in sph_gauges]
    period = base.waves.period or 1.0
    assert base.sph is not None
    rows = rows_for(outcomes, names, t_from=min(3 * period, 0.3 * base.scene.duration),
                    probes=[(p.name, p.z) for p in base.probes],
                    rho0=base.sph.rho0, g=base.scene.g)
    runner.write_csv(out / "study.csv", rows)
    chart(rows, out / "speed_accuracy.png", f"{base.scene.name}: error against cost")
    gauge_chart(rows, out, names, out / "gauges.png")
    return rows
