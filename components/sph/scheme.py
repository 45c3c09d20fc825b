"""WCSPH scheme: assembles a step's equation units from tables and runs them.

Tables (one entry per scene option, see ``units.py`` for the unit convention):

* ``CORE``       stage -> units always present (Tait EOS, continuity, pressure, body force)
* ``DELTA``      delta-SPH on/off by ``sph.delta > 0``
* ``VISCOSITY``  ``sph.viscosity`` -> a Model (artificial, laminar, or the k-epsilon plug-in
                 from ``components/sph/turbulence`` exposing ``MODEL``)
* ``WALL_VISCOSITY``  (``sph.walls``, ``sph.viscosity``) -> a Model that replaces the
                 ``VISCOSITY`` entry under that wall model (USAW + laminar: the
                 gamma-renormalised Laplacian with the no-slip wall shear, whose ``derive``
                 also lowers the viscous time-step factor ``visc_dt_factor``)
* ``WALLS``      ``sph.walls`` -> a Model (dummy particles here, USAW from ``components/
                 sph/usaw`` exposing ``MODEL``)

Plug-in modules are imported lazily by dotted name, so the core works without them and a
scene asking for a missing one gets a clear error.
"""

from __future__ import annotations

import importlib

import numpy as np
from numba import njit, prange

from . import droplets, dummy_walls, eos
from .continuity import CONTINUITY, DELTA_SPH
from .fused import FUSED
from .momentum import BODY_FORCE, PRESSURE
from .units import STAGES, Model, Unit, bind_args, invoke, specialise_unit
from .viscosity import ART_VISC, LAMINAR

CORE: dict[str, tuple[Unit, ...]] = {
    "state": (eos.TAIT,),
    "forces": (CONTINUITY, PRESSURE),
    "post": (BODY_FORCE,),
}
DELTA = {True: Model("delta-sph", units={"forces": (DELTA_SPH,)}), False: Model("no-delta")}
VISCOSITY: dict[str, Model | str] = {
    "artificial": Model("artificial", units={"forces": (ART_VISC,)}),
    "laminar": Model("laminar", units={"forces": (LAMINAR,)}),
    "k-epsilon": "components.sph.turbulence",
}
WALLS: dict[str, Model | str] = {
    "dummy": dummy_walls.MODEL,
    "usaw": "components.sph.usaw",
}
# the core's LAMINAR sum is not gamma-renormalised and its 0.125 h^2/nu step is unstable
# next to USAW walls (docs/results/sph_usaw.md section 6c)
WALL_VISCOSITY: dict[tuple[str, str], Model | str] = {
    ("usaw", "laminar"): "components.sph.usaw.laminar",
}
# explicit viscous limit dt <= visc_dt_factor h^2 / nu (Morris et al. 1997); a model's
# derive may lower it (never raise it)
VISC_DT_FACTOR = 0.125
CORE_INTEGRATED = (("u", "au"), ("w", "aw"), ("rho", "drho"))
# forces-stage unit sets replaced by one fused loop -> (fused unit, its parameter values)
FUSIONS = {
    frozenset(("continuity", "pressure_gradient", "delta_sph", "artificial_viscosity")):
        (FUSED, lambda q: {"fused_alpha": q["alpha"], "fused_nu": 0.0}),
    frozenset(("continuity", "pressure_gradient", "artificial_viscosity")):
        (FUSED, lambda q: {"fused_alpha": q["alpha"], "fused_nu": 0.0, "delta": 0.0}),
    frozenset(("continuity", "pressure_gradient", "delta_sph", "laminar_viscosity")):
        (FUSED, lambda q: {"fused_alpha": 0.0, "fused_nu": q["nu"]}),
    frozenset(("continuity", "pressure_gradient", "laminar_viscosity")):
        (FUSED, lambda q: {"fused_alpha": 0.0, "fused_nu": q["nu"], "delta": 0.0}),
}


def resolve(entry: Model | str, key: str, value: str) -> Model:
    """A table entry as a Model (importing a plug-in module's ``MODEL`` if needed)."""
    if isinstance(entry, Model):
        return entry
    try:
        mod = importlib.import_module(entry)
        model = mod.MODEL
    except (ImportError, AttributeError) as e:
        raise ValueError(f"{key}={value!r}: the plug-in {entry} is not available ({e})") from e
    if not isinstance(model, Model):
        raise ValueError(f"{key}={value!r}: {entry}.MODEL is not a units.Model")
    return model


def model_entries(p) -> list[tuple[str, str, Model | str]]:
    """(scene key, value, table entry) of the plug-in models of a parameter set."""
    visc = WALL_VISCOSITY.get((p.walls, p.viscosity), VISCOSITY[p.viscosity])
    return [("sph.walls", p.walls, WALLS[p.walls]),
            ("sph.viscosity", p.viscosity, visc),
            ("sph.delta", str(p.delta), DELTA[p.delta > 0])]


def models_for(p) -> list[Model]:
    """The plug-in models of a parameter set, then the lone-droplet reset (after the
    equation of state in the state stage)."""
    return [resolve(entry, key, value) for key, value, entry in model_entries(p)] + \
        [droplets.MODEL]


def base_params(p) -> dict[str, float]:
    """The core's parameter table, plus the keys of the selected plug-in models under the
    parameter names their ``derive`` hooks read (``SPHOptions.model_params``)."""
    d = {"rho0": p.rho0, "c0": p.c0, "h": p.h, "dr": p.dr, "g": p.g,
         "gx": p.body_force[0], "gz": -p.g + p.body_force[1], "alpha": p.alpha, "nu": p.nu,
         "delta": p.delta, "delta_hydro": 1.0 if p.delta_hydrostatic else 0.0,
         "noslip": 1.0 if p.slip == "no-slip" else 0.0, "cfl": p.cfl,
         "visc_dt_factor": VISC_DT_FACTOR}
    d.update(eos.derive(d))
    d.update(p.model_params())
    return d


def derive_params(p, models: list[Model]) -> dict[str, float]:
    """``base_params`` updated by every model's ``derive``, in model order."""
    params = base_params(p)
    for m in models:
        if m.derive is not None:
            params.update(m.derive(params))
    return params


@njit(cache=True, parallel=True, nogil=True)
def zero_rows(n, arrays):
    """Rows [0, n) of every array of the tuple ``arrays`` set to 0 (one parallel region)."""
    m = len(arrays)
    for i in prange(n):
        for q in range(m):
            arrays[q][i] = 0.0


class Scheme:
    """Units per stage, their bound arguments, and ``evaluate`` (stages 2-5 of a step)."""

    def __init__(self, p, store, search, halo=None, fuse: bool = True) -> None:
        self.p = p
        self.store = store
        self.search = search
        self.halo = halo
        self.models = models_for(p)
        self.params: dict[str, float] = derive_params(p, self.models)
        self.stages: dict[str, list[Unit]] = {s: list(CORE.get(s, ())) for s in STAGES}
        for m in self.models:
            for s, units in m.units.items():
                self.stages[s].extend(units)
        names = frozenset(u.name for u in self.stages["forces"])
        if fuse and names in FUSIONS:
            unit, extra = FUSIONS[names]
            self.stages["forces"] = [unit]
            self.params.update(extra(self.params))
        # the pair symbols wij, fij are filled only when a unit of a scheme on this search
        # reads them (a second scheme on it, e.g. an unfused reference, can only add them)
        self.symbols = any(u.phase == "pair" and u.symbols for u in self.units())
        search.symbols = self.symbols if search.schemes == 0 else \
            search.symbols or self.symbols
        search.schemes += 1
        self.integrated = list(CORE_INTEGRATED)
        for u in self.units():
            for name, value in u.fields:
                store.add_field(name, value)
            for f, r in u.integrates:
                if (f, r) not in self.integrated:
                    store.add_field(f, 0.0)
                    store.add_field(r, 0.0)
                    self.integrated.append((f, r))
        for f, _ in self.integrated:
            store.add_field(f + "_h", 0.0)
        self.accumulators = [r for _, r in self.integrated]
        self.arrays: dict[str, np.ndarray] = {}
        self.on_permute: list = []
        self._bound_key = None
        self._bound: dict[str, list] = {}

    def units(self) -> list[Unit]:
        return [u for s in STAGES for u in self.stages[s]]

    def setup_models(self, geometry) -> None:
        """Call each model's ``setup`` once particles exist (global arrays)."""
        for m in self.models:
            if m.setup is not None:
                self.arrays.update(m.setup(self.store, geometry, self.params) or {})
        self._bound_key = None

    def _bind(self) -> None:
        key = (self.store.version, self.search.version, len(self.arrays))
        if key == self._bound_key:
            return
        arrays = {**self.search.arrays(), **self.arrays, **self.store.arrays()}
        pairs = self.search.pairs()
        n = self.store.n
        self._bound = {}
        for s in STAGES:
            self._bound[s] = []
            for u in self.stages[s]:
                args = bind_args(u, arrays, self.params)
                # the kernel compiled for these argument types (components/jit.py): the
                # bound arrays stay the same objects until the key changes, and the pair
                # arrays keep their types
                self._bound[s].append((u, args, specialise_unit(u, n, pairs, args)))
        self._bound_key = key

    def evaluate(self) -> None:
        """Stages state -> walls -> forces -> post on the current pair arrays."""
        if self.symbols and not self.search.has_symbols:
            raise RuntimeError("the pair arrays were built without the symbols wij, fij that "
                               "this scheme's units read: build the neighbour search again")
        self._bind()
        n = self.store.n
        pairs = self.search.pairs()
        for s in STAGES:
            if s == "forces":
                zero_rows(n, tuple(self.store[r] for r in self.accumulators))
            for u, args, fn in self._bound[s]:
                invoke(u, n, pairs, args, fn)
            if self.halo is not None and s != "post":
                self.halo.sync(self.store)
