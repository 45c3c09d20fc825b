"""USAW hydrostatic tank through the core solver (sph.walls = "usaw").

Criteria at H = 0.5 m, dr = H/50, 2 s: bottom pressure within 2 % of rho g H,
99th percentile of the spurious speed < 1 % of sqrt(g H), maximum < 2 %, no particle
through a wall. Scene: ``report.tank_scene_usaw`` (c0 = 10 sqrt(gH), h = 1.5 dr,
alpha = 0.05) with the energy-balanced continuity wall term (usaw_cwall = 2, default).
With Ferrand's consistent wall term (usaw_cwall = 1) the walls inject energy and the bed
pressure keeps a +-6 % acoustic oscillation (strict xfail below, so a change shows up).
The default test runs H/25 (~20 s on one core); the issue resolution is behind
``-m slow``. Measured values: docs/results/sph_usaw.md.
"""

from __future__ import annotations

import numpy as np
import pytest

from validation.sph.usaw.report import run_tank


def common_checks(r: dict) -> None:
    s = r["solver"]
    assert r["z"].min() > 0.0 and r["x"].min() > 0.0 and r["x"].max() < 1.0  # tank walls
    assert s.guard.state["escaped"] == 0
    assert abs(s.fluid_mass() / s.mass0 - 1.0) < 1e-12
    # gamma integrated by the ODE (8) over thousands of steps vs the exact closed form
    assert r["gamma_err"] < 1e-3


def issue_criteria(r: dict) -> None:
    common_checks(r)
    assert np.percentile(r["speed"], 99) < 0.01
    assert r["speed"].max() < 0.02
    late = r["p_bed"][r["t"] > 1.5 - 1e-9]  # every 0.01 s over the last 0.5 s, 3 probes
    assert np.all(np.abs(late - 1.0) < 0.02), (late.min(), late.max())


def test_usaw_tank_coarse() -> None:
    """H/25: the issue's criteria already hold at half the resolution."""
    issue_criteria(run_tank(25, sample=0.05))


@pytest.mark.slow
def test_usaw_tank_issue_resolution() -> None:
    issue_criteria(run_tank(50))


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="usaw_cwall = 1 (Ferrand's consistent continuity) "
                   "injects energy: the bed pressure oscillates by ~+-6 % at H/50")
def test_usaw_tank_consistent_wall_term_bed_pressure() -> None:
    r = run_tank(50, cwall=1.0)
    late = r["p_bed"][r["t"] > 1.5 - 1e-9]
    assert np.all(np.abs(late - 1.0) < 0.02)
