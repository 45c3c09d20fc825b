"""The [sph] table: every option of the SPH solver, its default, bounds, unit and meaning.

``SPHOptions`` is the one home of the SPH keys: the scene schema takes it as its [sph]
table, docs/scenes.md lists it (one group per class below, in field order), and the service
validates its setup with it (``params.params_from_scene``). ``SPHParams`` extends it with
what the solver reads from the rest of the scene. Rules between these keys and the rest of
the scene are in ``wavecouple/scene_rules.py``; physics checks (resolution, stability,
geometry) in ``params.check_params``.

Model keys (``needs = (option, value)``) set a plug-in model (dummy-wall contact, USAW,
k-epsilon); given while that model is not selected they are an error, never ignored.
"""

from __future__ import annotations

from typing import Literal

from components.options import Options, meta, option


class FluidBox(Options):
    """[[sph.fluid]]: initial water, hydrostatic below the box top."""

    box: tuple[float, float, float, float] = option(..., "[x0, z0, x1, z1] of the box", "m")


class RefineZone(Options):
    """[[sph.refine]]: a zone of finer particles at the right end (components/sph/refine)."""

    x0: float = option(..., "left end of the zone: the zone's own finer particles solve "
                       "[x0, sph.x1], driven at x0 by the coarse solution through a driven "
                       "buffer (as the wave model drives sph.x0)", "m")
    ratio: int = option(2, "the coarse sph.dr over the zone's particle spacing", ge=2, le=8)
    window: float | None = option(
        None, "exchange window: the coarse particles advance one window, then the zone "
        "sub-cycles through it, driven by the coarse state linear in time between the "
        "window's ends (unset: every coarse step is a window)", "s", gt=0)


class DomainOptions(Options):
    """Domain, resolution and physics."""

    x0: float | Literal["auto"] = option(
        0.0, "left end of the fluid domain, the coupling interface; 'auto': placed by the "
        "plan (wavecouple plan), coupled scenes only", "m")
    x1: float = option(2.5, "right end of the fluid domain", "m")
    dr: float = option(0.01, "particle spacing", "m", gt=0)
    c0: float = option(20.0, "numerical speed of sound; at least 5 sqrt(g H) for every fluid "
                       "box (Mach <= 0.2)", "m/s", gt=0)
    rho0: float = option(1000.0, "reference density", "kg/m3", gt=0)
    kernel: Literal["wendland_c2"] = option("wendland_c2", "the kernel (Wendland C2, support 2h)")
    # 2.0 (support 4 dr, ~50 neighbours): at 1.3 (~21) the gravest sloshing mode of a closed
    # tank runs 4-6 % fast and loses half its amplitude in four periods at any resolution,
    # and an Airy wave from the open boundary falls 8 % behind per wavelength; at 2.0 the
    # frequency is within 1 % (docs/results/sph.md, "Standing wave")
    h_over_dr: float = option(2.0, "smoothing length h over dr (2.0: ~50 neighbours)", ge=1.0,
                              le=2.5)
    walls: Literal["usaw", "dummy"] = option(
        "dummy", "wall model: unified semi-analytical walls (Ferrand et al. 2013) or dummy "
        "particles")
    slip: Literal["no-slip", "free-slip"] = option("no-slip", "wall velocity condition")
    viscosity: Literal["k-epsilon", "laminar", "artificial"] = option(
        "artificial", "viscous model")
    alpha: float = option(0.02, "artificial viscosity coefficient (viscosity = 'artificial')",
                          ge=0)
    nu: float = option(1.0e-6, "kinematic viscosity ('laminar', which needs nu > 0; the "
                       "molecular part of 'k-epsilon' and of sph.wall_friction)", "m2/s", ge=0)
    delta: float = option(0.1, "delta-SPH density diffusion coefficient (0: off)", ge=0)
    delta_hydrostatic: bool = option(True, "hydrostatic correction of the delta-SPH term")
    cfl: float = option(0.25, "time step dt = cfl h / (c0 + |v|max)", gt=0, le=0.5)
    z1: float = option(0.3, "top of the side walls", "m")
    left: Literal["open", "wall", "outlet", "periodic"] = option(
        "wall", "left end: 'open' is the driven buffer (inlet/outlet by the flow; needs "
        "coupling); 'outlet' is rejected at the left end; 'periodic' on both ends or none")
    right: Literal["wall", "outlet", "periodic"] = option(
        "wall", "right end: a wall, a passive outlet buffer on [x1, x1 + outlet_layers dr], "
        "or periodic")
    body_force: tuple[float, float] = option(
        (0.0, 0.0), "[fx, fz], body acceleration added to gravity (channel flows)", "m/s2")
    fluid: list[FluidBox] = option(
        [], "initial water, [[sph.fluid]] boxes; a coupled scene without them starts full of "
        "still water")


class GuardOptions(Options):
    """Run guards and bookkeeping."""

    density_tolerance: float = option(
        0.1, "stop when a fluid density leaves rho0 (1 +- tolerance)", gt=0, lt=1)
    dt_min_ratio: float = option(1.0e-3, "stop when dt falls below this times the at-rest dt",
                                 gt=0)
    sort_every: int = option(20, "steps between locality sorts of the particle store", ge=1)
    max_steps: int = option(10_000_000, "hard cap on steps (an error when reached)", ge=1)


class RefineOptions(Options):
    """Finer particles where they pay (components/sph/refine)."""

    refine: list[RefineZone] = option(
        [], "[[sph.refine]] zones of finer particles (one, at the right end: the structure); "
        "the coarse particles run everywhere, the zone's replace them in the outputs over "
        "[x0, sph.x1]")


class ParallelOptions(Options):
    """Parallel run (components/sph/mpi)."""

    ranks: int = option(
        1, "MPI ranks of the SPH service: above 1, `wavecouple run` starts it under the "
        "venv's mpiexec -n ranks (slabs along x, the inlet buffer on the first, the outlet "
        "on the last; dummy walls and artificial viscosity, no periodic ends; checkpoints "
        "restore on as many ranks); each rank "
        "runs NUMBA_NUM_THREADS numba threads", ge=1, le=4096)


class OpenBoundaryOptions(Options):
    """Open boundary: the driven buffer at left = 'open' (on [x0 - buffer_layers dr, x0]),
    the outlet at right = 'outlet', the damping zone (components/sph/open_boundary)."""

    buffer_layers: int = option(6, "driven-buffer thickness D, at least the kernel support 2h",
                                "dr", ge=1)
    buffer_density: Literal["hydrostatic", "extrapolated"] = option(
        "extrapolated", "buffer pressure: hydrostatic of the imposed eta, or the fluid "
        "pressure mirrored across the interface")
    buffer_drive_at: Literal["face", "centre"] = option(
        "face", "where the driving state is asked: the buffer's inner face x0, or its centre "
        "x0 - D/2")
    buffer_motion: Literal["horizontal", "rows", "follow"] = option(
        "horizontal", "how driven buffer particles move: with u(z) on their rows carrying "
        "w = 0 (horizontal), the same carrying the imposed w (rows), or with u(z) and w(z) "
        "(follow)")
    # the ledger holds SPH to the imposed flux: right when the rest of the domain can take
    # it; coupled scenes leave it off (wavecouple/scene_rules.py MODE_DEFAULTS)
    buffer_flux_control: Literal["ledger", "none"] = option(
        "ledger", "'ledger': the buffer gains or loses a particle whenever the mass that "
        "crossed x0 falls 0.7 particle behind the imposed flux; 'none'")
    buffer_hole: float = option(0.9, "a buffer site is a hole when no particle lies within "
                                "this distance (eq. 10)", "dr", ge=0.5, le=1.0)
    # 0.7 ~ 1/sqrt(2): no point of a full square lattice is farther from its nearest node
    translation_hole: float = option(
        0.7, "a translated copy T(r) (eq. 9) is created when no particle lies within this "
        "distance (from buffer_min_spacing to buffer_hole)", "dr", gt=0)
    buffer_min_spacing: float = option(
        0.5, "buffer particles closer than this to another particle are removed (below "
        "buffer_hole)", "dr", gt=0)
    interface_column: float = option(
        4.0, "width of the fluid column next to the buffer where eta is measured", "dr",
        ge=0.5, le=10.0)
    outlet_mode: Literal["passive", "driven"] = option(
        "passive", "outlet velocity mirrored from the fluid, or driven by the inlet's data "
        "(through-flow; needs left = 'open')")
    outlet_layers: int = option(6, "outlet buffer thickness, at least the kernel support",
                                "dr", ge=1)
    outlet_level: float | None = option(
        None, "still level of the outlet (unset: the initial water level at x1)", "m")
    outlet_density: Literal["hydrostatic", "extrapolated"] = option(
        "hydrostatic", "outlet pressure: hydrostatic of the level, or extrapolated")
    outlet_absorb_time: float = option(
        0.0, "> 0: absorbing outlet, the level follows sqrt(H/g) (u - u_mean) with u_mean "
        "averaged over this time; 0: fixed level", "s", ge=0)
    damping_length: float = option(0.0, "damping zone ending at x1, at most 80 % of the "
                                   "domain (0: none)", "m", ge=0)
    damping_sigma: float | None = option(
        None, "peak damping rate of that zone (unset: 3 sqrt(g/h))", "1/s", gt=0)


DUMMY, USAW, KEPS = ("walls", "dummy"), ("walls", "usaw"), ("viscosity", "k-epsilon")


class ModelOptions(Options):
    """Wall and turbulence model keys, each read only with its model selected."""

    # at most 0.8: still water on a 1/3 slope relaxes to 0.83 dr of the wall particles, and
    # a longer reach pushes it (wall_contact.check rejects 0 < range <= 0.5)
    wall_contact_range: float = option(
        0.75, "reach of the wall contact force (0: off, else above 0.5): holds films the "
        "mirrored wall pressure lets through", "dr", needs=DUMMY, param="contact_range",
        ge=0, le=0.8)
    # the lattice is the layout of the fluid and the obstacles; on a slope its nodes step
    # by a dr every cot(beta) dr, a 1-dr riser in front of a film one or two particles
    # thick (docs/results/sph.md, "Solitary-wave run-up")
    bed_layout: Literal["columns", "lattice"] = option(
        "columns", "dummy particles under the bed: 'columns' of the lattice shifted so the "
        "bed lies on their top face at each column's centre (a smooth slope); 'lattice': "
        "the lattice nodes, a staircase on a slope (the same on a flat bed at the lowest "
        "bed point)", needs=DUMMY)
    # the free-slip wall leaves a thin run-up tongue nothing but gravity to brake it, the
    # no-slip mirror with artificial viscosity brakes it far too hard (docs/results/sph.md,
    # "Solitary-wave run-up")
    wall_friction: bool = option(
        False, "the walls' shear stress on the fluid from the wall law (smooth, or rough of "
        "wall_friction_roughness; molecular viscosity sph.nu), spread over the first ~2 dr "
        "of fluid; needs sph.slip = 'free-slip'", needs=DUMMY, param="friction")
    wall_friction_roughness: float = option(
        0.0, "equivalent sand roughness k_s of the walls' friction (0: smooth)", "m",
        needs=("wall_friction", True), param="friction_ks", ge=0)
    # segments of length dr within 2h: about 8 h/dr, plus 4 at a corner
    usaw_max_segments: int = option(
        32, "K, most wall segments one particle may see within 2h (overflow is counted in "
        "usaw_stats[0])", needs=USAW, param="usaw_max_segments", ge=4, le=256)
    # at most 0.5: the first fluid row sits at dr/2 from the wall
    usaw_wall_dmin: float = option(0.25, "smallest wall distance in the wall fluxes", "dr",
                                   needs=USAW, param="usaw_dmin", gt=0, le=0.5)
    usaw_continuity_wall: float = option(
        2.0, "continuity wall-term weight: 2 energy-balanced, 1 Ferrand et al.'s consistent "
        "form (docs/results/sph_usaw.md section 4)", needs=USAW, param="usaw_cwall", ge=1,
        le=2)
    k_init: float = option(1e-6, "initial k", "m2/s2", needs=KEPS, param="keps_k0", gt=0)
    eps_init: float = option(1e-7, "initial epsilon", "m2/s3", needs=KEPS, param="keps_eps0",
                             gt=0)
    wall_roughness: float = option(
        0.0, "equivalent sand roughness k_s of the walls (0: smooth log law)", "m",
        needs=KEPS, param="keps_ks", ge=0)
    k_min: float = option(1e-12, "positivity floor of k (every use is counted in keps_stats)",
                          "m2/s2", needs=KEPS, param="keps_k_min", gt=0)
    eps_min: float = option(1e-14, "positivity floor of epsilon (counted in keps_stats)",
                            "m2/s3", needs=KEPS, param="keps_eps_min", gt=0)


class SPHOptions(ModelOptions, OpenBoundaryOptions, RefineOptions, ParallelOptions,
                 GuardOptions, DomainOptions):
    """[sph]: the 2-D WCSPH model (near field, structures). The groups are the base
    classes, in field order: domain, guards, parallel run, refinement, open boundary,
    models."""

    @classmethod
    def model_keys(cls) -> dict[str, tuple[str, str]]:
        """{key: (option, value) it needs} of every model key."""
        return {k: meta(cls, k)["needs"] for k in cls.model_fields if "needs" in meta(cls, k)}

    @property
    def bed_columns(self) -> bool:
        """The bed's dummy particles are in the columns layout (dummy walls only)."""
        return self.walls == "dummy" and self.bed_layout == "columns"

    def reads(self, key: str) -> bool:
        """Whether the solver reads ``key`` with these choices (a model key only with its
        model selected)."""
        needs = meta(type(self), key).get("needs")
        return needs is None or getattr(self, needs[0]) == needs[1]

    def unselected_model_keys(self) -> list[str]:
        """The model keys given (set explicitly) while their model is not selected."""
        return [k for k in self.model_keys() if k in self.model_fields_set and not self.reads(k)]

    def model_params(self) -> dict[str, float]:
        """The keys of the selected plug-in models as {model parameter: value}."""
        return {meta(type(self), k)["param"]: getattr(self, k) for k in self.model_keys()
                if self.reads(k) and "param" in meta(type(self), k)}


def plugin_defaults(needs: tuple[str, str]) -> dict[str, float]:
    """{model parameter: default} of the keys of one plug-in model (its tables' fallback
    when a parameter table comes without them, as in the unit tests)."""
    return {meta(SPHOptions, k)["param"]: float(SPHOptions.default(k))
            for k, n in SPHOptions.model_keys().items()
            if n == needs and "param" in meta(SPHOptions, k)}
