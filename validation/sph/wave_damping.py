"""How fast SPH damps a gravity wave: the gravest sloshing mode of a closed tank.

The tank and its start are ``validation.sph.cases.standing_wave`` (h = 0.5 m, 1 m long,
kh = pi/2, a = 0.02 h, c0 = 20 m/s, dummy walls): here over more periods, for one set of
[sph] keys at a time. The measure is the decay rate gamma of the mode's amplitude
(least-squares first harmonic in each period from the second on, the first holding the
start's settling; gamma from a line through their logarithms). The oracle is linear
viscous theory: a free-slip standing wave decays at 2 nu k^2 (Lamb 1932, art. 348); the
nominal viscosity of Monaghan's artificial term is nu = alpha h c0 / 8 in 2-D. A no-slip
wall adds a boundary layer sqrt(2 nu / omega) thick, which that viscosity makes about 50
times water's.

    python -m validation.sph.wave_damping --n 25 --periods 8 --set slip=no-slip --set alpha=0.01
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from validation.sph.cases import standing_wave


def decay_rate(t: np.ndarray, y: np.ndarray, omega: float) -> tuple[float, list[float]]:
    """gamma (1/s) of y(t) ~ A exp(-gamma t) sin(omega t + phi), from the first-harmonic
    amplitude of every whole period after the first; and those amplitudes."""
    period = 2 * math.pi / omega
    centres, amps = [], []
    p = 1
    while (p + 1) * period <= t[-1] + 1e-9:
        m = (t >= p * period) & (t < (p + 1) * period)
        M = np.c_[np.sin(omega * t[m]), np.cos(omega * t[m]), np.ones(m.sum())]
        c = np.linalg.lstsq(M, y[m], rcond=None)[0]
        centres.append((p + 0.5) * period)
        amps.append(math.hypot(c[0], c[1]))
        p += 1
    if len(amps) < 2:
        raise ValueError(f"decay_rate: {len(amps)} whole period(s) after the first; needs 2")
    return float(-np.polyfit(centres, np.log(amps), 1)[0]), amps


def run(n_depth: int, periods: float, sph_set: dict) -> dict:
    """The sloshing mode with ``sph_set`` over ``periods``: gamma, the nominal viscous
    oracle 2 nu k^2 (artificial viscosity) and the amplitudes per period."""
    r = standing_wave(n_depth, periods=periods, sph_set=sph_set)
    t, y = np.array(r["t"]), np.array(r["y"])
    gamma, amps = decay_rate(t, y, r["omega_theory"] * r["omega_ratio"])
    nu = (r["alpha"] * r["h_over_dr"] * r["dr"] * r["c0"] / 8.0
          if r["viscosity"] == "artificial" else r["nu"])
    return {"sph_set": sph_set, "n_depth": n_depth, "particles": r["particles"],
            "gamma": gamma, "gamma_viscous_oracle": 2.0 * nu * r["k"] ** 2,
            "omega_ratio": r["omega_ratio"], "amplitudes": [round(a, 4) for a in amps]}


def _value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=25, help="particles over the depth")
    ap.add_argument("--periods", type=float, default=8.0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="an [sph] key of the tank (slip, alpha, viscosity, delta, ...)")
    ns = ap.parse_args(argv)
    sph_set = {}
    for item in ns.set:
        key, sep, value = item.partition("=")
        if not sep:
            ap.error(f"--set {item!r}: expected KEY=VALUE")
        sph_set[key.removeprefix("sph.")] = _value(value)
    try:
        print(json.dumps(run(ns.n, ns.periods, sph_set)))
    except ValueError as e:          # too few periods, or [sph] keys the tank refuses
        ap.error(str(e))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
