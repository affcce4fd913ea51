"""What ``gearstiff run`` computes for a case: settings, pairs, load points and steps.

Steps (``id`` in brackets; ``PAIR`` runs over :func:`validated_pairs`):

1. geometry checks, the gearbox's kinematics and a drawing of each pair [``geometry``];
2. PEM and ISO 6336-1 stiffness of each pair [``pem/PAIR``, ``iso/PAIR``];
3. FE mesh stiffness at the rated driver torque [``fe/PAIR``], at the case's load points
   [``fe_load/PAIR/i``], and the FE fields of one position as VTU and PNG
   [``fe_fields/PAIR``];
4. Fourier surrogates of the FE and PEM curves of each gear pair [``fit/fe/PAIR``,
   ``fit/pem/PAIR``] (a spline joint has all teeth engaged at once: no curve to fit);
5. modal analysis [``modes``]; dynamics at the rated point with PEM stiffness and with
   FE-calibrated stiffness [``dynamics/pem``, ``dynamics/fe``];
6. the HTML report [``report``];
7. for each gear pair with a profile modification, FE and PEM transmission-error maps over
   ``Settings.te_torque_fractions`` of the rated torque [``te/fe/PAIR``, ``te/pem/PAIR``]
   (:mod:`gearstiff.validation.te_steps`);
8. for a gearbox, once the FE is done, the Campbell diagram [``campbell``], the response over
   speed [``response``] and, with ``Settings.studies``, the reference paper's parameter
   studies [``studies/NAME``] (:mod:`gearstiff.validation.dynamics_steps`).

A step is a :class:`PlannedStep`: its id, its kind (the library function it runs,
:data:`gearstiff.validation.steps.STEP_FUNCTIONS`), its pair and its options. Which parts of
the case a step reads is :func:`case_key`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from gearstiff.geometry.cache import stable_hash
from gearstiff.geometry.errors import GearstiffError
from gearstiff.validation.common import one_line

__all__ = [
    "Plan",
    "PlannedStep",
    "Settings",
    "case_key",
    "geometry_twins",
    "load_torques",
    "make_plan",
    "validated_pairs",
]


@dataclass(frozen=True)
class Settings:
    """Pipeline settings (the report's provenance lists them).

    Attributes
    ----------
    quick : bool
        Coarse smoke-run settings (:meth:`quick_settings`).
    fe_positions : int
        FE rotation positions per mesh period.
    fe_quality : str
        FE mesh quality level (``coarse``, ``default``, ``fine``).
    load_points : int or None
        How many of the case's load points (``[studies] load_torque_Nm``) FE runs at, spread
        over the list (``None``: all).
    fit_harmonics : int or None
        Harmonic count of the Fourier surrogates. With ``fit_smoothing`` it is the recipe of
        the PEM surrogates the PEM-driven dynamics uses (10 harmonics, Lanczos factors), so
        that the FE-calibrated and the PEM-driven runs differ by the stiffness source only,
        not by truncation. The fits' RMS and maximum errors are reported. ``None``: the
        automatic choice for ``fit_tol_rms`` (which a TVMS with sharp single/double steps may
        not reach: the Gibbs limit; the step then fails with the fit's message).
    fit_tol_rms : float
        RMS error relative to the mean for the automatic choice.
    fit_smoothing : str
        ``"lanczos"`` or ``"none"`` (``gearstiff fit --smoothing``).
    jobs : int
        Worker processes for the FE steps (1: in the main process). Results do not depend on
        it.
    pair_torque_Nm : float or None
        Driver torque of every pair of a case of kind "pair" (which has no operating point to
        derive rated torques from), N m. Refused for a gearbox case.
    te_torque_fractions : tuple of float
        Driver torques of the transmission-error maps of the pairs with a profile
        modification, as multiples of the rated torque (ascending, 1.0 among them;
        :mod:`gearstiff.validation.te_steps`); at the FE quality and positions above.
    campbell_speeds : int
        Input speeds of the Campbell diagram, from 10 % to 130 % of rated (121: every 1 %).
    response_speeds : int or None
        Input speeds of the response over speed over the same range; None: 201 (every
        0.6 %), or 13 (every 10 %) with ``quick``: both grids hold the rated speed.
    studies : bool
        Run the reference paper's parameter studies (110 steady-state runs over the
        excitations' whole common period on the built-in case: about 8 minutes on 2 cores, so
        only when asked, ``gearstiff run --studies``; ``gearstiff study`` runs them alone).
    dynamics_record_window : {"lcm", "meshes"}
        What the rated-point dynamics records: the least common period of all excitations
        (4 s on the reference gearbox: every shaft order and mesh frequency in whole periods),
        or, with ``quick``, the mesh frequencies' common period only (the record's ``window``
        states the spectral resolution it gives up).
    fe3d : bool
        Add the 3D FE steps across the face width (:mod:`gearstiff.validation.fe3d_pipeline`:
        3D against plane strain and plane stress per gear pair, 3D stress pictures); full
        settings only. The slice model's K_H-beta runs in every run.
    """

    quick: bool = False
    fe_positions: int = 48
    fe_quality: str = "default"
    load_points: int | None = None
    fit_harmonics: int | None = 10
    fit_tol_rms: float = 0.01
    fit_smoothing: str = "lanczos"
    jobs: int = field(default_factory=lambda: max(1, min(2, os.cpu_count() or 1)))
    pair_torque_Nm: float | None = None
    te_torque_fractions: tuple[float, ...] = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)
    # dynamics over speed (validation.dynamics_steps): see the docstring's last entries
    campbell_speeds: int = 121
    response_speeds: int | None = None
    studies: bool = False
    dynamics_record_window: str = "lcm"
    fe3d: bool = False  # 3D FE across the face width (validation.fe3d_pipeline)

    @classmethod
    def quick_settings(cls) -> Settings:
        """Coarse FE at 24 positions (the fewest that resolve the dynamics' 10 harmonics),
        one load point (the lightest) besides the rated one, TE maps at four torques, the
        rated-point dynamics recorded over the mesh frequencies' common period."""
        return cls(quick=True, fe_positions=24, fe_quality="coarse", load_points=1,
                   te_torque_fractions=(0.25, 0.5, 1.0, 2.0), dynamics_record_window="meshes")

    def describe(self) -> str:
        """The FE settings in words (``gearstiff run --help`` states them from here)."""
        n = self.load_points
        loads = ("every load point of the case" if n is None else
                 "no load point" if n == 0 else "the case's lightest load point" if n == 1
                 else f"{n} load points spread over the case's")
        te = self.te_torque_fractions
        return (f"FE quality {self.fe_quality!r}, {self.fe_positions} positions per mesh "
                f"period, the rated torque and {loads}; for a pair with a profile "
                f"modification, FE and PEM transmission-error maps at {len(te)} torques from "
                f"{te[0]:g} to {te[-1]:g} x rated"
                # across the face width (validation.fe3d_pipeline): measured cost
                "; K_H-beta by the slice model for every gear pair (a few s each)"
                + ("; 3D FE per gear pair at mid single zone (coarse 3D: about 30-65 s and "
                   "1.4-3.8 GB per pair on the reference gearbox, 2.5 min for its three "
                   "pairs plus 0.5 min for the 3D stress fields)" if self.fe3d else
                   "; no 3D FE (--fe3d adds it: about 3 min on the reference gearbox)")
                # dynamics over speed (validation.dynamics_steps)
                + f"; for a gearbox, the Campbell diagram at {self.campbell_speeds} and the "
                f"response at {self.response_speeds} input speeds from 10 to 130 % of rated"
                + ("" if self.dynamics_record_window == "lcm" else
                   "; the rated-point dynamics recorded over the mesh frequencies' common "
                   "period only (not the shaft orders')")
                + ("; the reference paper's parameter studies" if self.studies else
                   "; no parameter studies (--studies adds them: about 8 min)"))

    def __post_init__(self) -> None:
        from gearstiff.validation.fe_records import FE_MAX_POSITIONS

        if self.fe_positions < 8:
            raise GearstiffError(f"fe_positions = {self.fe_positions} is below the minimum 8")
        if self.fe_positions > FE_MAX_POSITIONS:
            raise GearstiffError(f"fe_positions = {self.fe_positions} is above the maximum "
                                 f"{FE_MAX_POSITIONS} (validation.fe_records.FE_MAX_POSITIONS)")
        if self.load_points is not None and self.load_points < 0:
            raise GearstiffError(f"load_points = {self.load_points} must be >= 0")
        if not (self.fit_tol_rms > 0.0):
            raise GearstiffError(f"fit_tol_rms = {self.fit_tol_rms} must be > 0")
        if self.fit_smoothing not in ("lanczos", "none"):
            raise GearstiffError(f"fit_smoothing = {self.fit_smoothing!r} is not one of "
                                 "('lanczos', 'none')")
        if self.jobs < 1:
            raise GearstiffError(f"jobs = {self.jobs} must be >= 1")
        t = self.pair_torque_Nm
        if t is not None and not (math.isfinite(t) and t > 0.0):
            raise GearstiffError(f"pair_torque_Nm = {t} must be finite and > 0")
        from gearstiff.validation.te_steps import check_te_fractions  # TE maps

        check_te_fractions(self.te_torque_fractions)
        if self.fe3d and self.quick:  # across the face width (validation.fe3d_pipeline)
            raise GearstiffError("fe3d = True needs the full settings: the 3D FE steps do not "
                                 "run with quick")
        # dynamics over speed: the quick run's grid is coarser
        if self.response_speeds is None:
            object.__setattr__(self, "response_speeds", 13 if self.quick else 201)
        if self.dynamics_record_window not in ("lcm", "meshes"):
            raise GearstiffError(f"dynamics_record_window = {self.dynamics_record_window!r} "
                                 "is not one of ('lcm', 'meshes')")
        for name in ("campbell_speeds", "response_speeds"):
            if getattr(self, name) < 2:
                raise GearstiffError(f"{name} = {getattr(self, name)} is below the minimum 2")


def case_key(case: Any, kind: str, pair: str | None) -> str:
    """Hash of the parts of ``case`` a step of ``kind`` on ``pair`` reads.

    Per-pair steps (``pem``, ``iso``, ``fe``, ``fe_fields``) read the case's name and kind, the
    material, the tooth system, the pair (or spline) and its two gears, the layout (centre
    distances) and the operating point (rated torques); not the shafts, excitation or
    studies. ``fit`` reads no case at all (only its upstream record). Every other step reads
    the whole case.
    """
    if kind == "fit":
        return ""
    if kind in ("pem", "iso", "fe", "fe_fields", "te", "face_load", "fe3d", "fe3d_fields") \
            and pair is not None:
        parts: dict[str, Any] = {
            k: getattr(case, k)
            for k in ("name", "kind", "material", "rack", "module_m", "layout", "operating_point")
        }
        if pair in case.splines:
            parts["spline"] = case.splines[pair]
        elif pair in case.pairs:
            p = case.pairs[pair]
            parts["pair"] = p
            parts["gears"] = {p.driver: case.gears[p.driver], p.driven: case.gears[p.driven]}
        return stable_hash(parts)
    return case.hash


def validated_pairs(case: Any) -> dict[str, str]:
    """Pair name -> role for the pairs the pipeline validates.

    A gearbox case: the first input pinion's mesh with the primary gear, the sun-planet and
    planet-ring meshes, both spline joints, and every other gear mesh of the dynamic model
    that is not a geometric twin of one of these. A pair case: every pair it defines.
    """
    if case.layout is None:
        return {name: ("spline joint" if name in case.splines else "gear pair")
                for name in case.pair_names()}
    lay = case.layout
    roles: dict[str, str] = {}

    def find(driver: str, driven: str, role: str) -> None:
        for name, p in case.pairs.items():
            if p.driver == driver and p.driven == driven:
                roles[name] = role
                return

    find(lay.input_pinions[0], lay.primary_gear, "input stage")
    find(lay.sun, lay.planet, "sun-planet")
    find(lay.planet, lay.ring, "planet-ring, internal")
    roles[lay.input_spline] = "input spline joint (g2 hub - spline shaft)"
    roles[lay.output_spline] = "output spline joint (spline shaft - sun shaft)"
    # every other gear mesh needs its own FE curve for the FE-calibrated dynamics, unless it
    # is a geometric twin of one above
    twins = geometry_twins(case, list(roles))
    for name in case.pairs:
        if name not in roles and name not in twins:
            roles[name] = "gear mesh of the dynamic model"
    return roles


def geometry_twins(case: Any, names: Sequence[str]) -> dict[str, str]:
    """Gear pairs of ``case`` outside ``names`` that are geometrically identical to one in it.

    Two pairs are twins when their driver specs, driven specs (all fields but the gear name)
    and centre distances are equal: their mesh stiffness is the same function of the driver
    rotation, so one FE cycle serves both (the reference gearbox's ``g12_g2`` is ``g11_g2``'s
    twin). Returns ``{pair: twin in names}``.
    """
    from dataclasses import replace

    def signature(name: str) -> Any:
        p = case.pairs[name]
        return stable_hash({"driver": replace(case.gears[p.driver], name=""),
                            "driven": replace(case.gears[p.driven], name=""),
                            "center_distance_m": p.center_distance_m})

    known = {signature(n): n for n in names if n in case.pairs}
    return {n: known[signature(n)] for n in case.pairs
            if n not in names and signature(n) in known}


def load_torques(case: Any, gearbox: Any, rated_Nm: float, count: int | None) -> list[float]:
    """Driver torques of a pair at the case's load points.

    The case's ``[studies] load_torque_Nm`` are output (carrier) torques; each pair carries its
    share in proportion: ``T_driver = T_driver,rated * T_load / T_carrier,rated``. ``count``
    picks that many points spread over the sorted list (both ends for 2, the lightest for 1);
    None takes all.
    """
    if case.studies is None:
        return []
    t_c = gearbox.torques_Nm["carrier"]
    loads = sorted(set(case.studies.load_torque_Nm))
    if count is not None and count < len(loads):
        if count <= 0:
            return []
        if count == 1:
            loads = [loads[0]]  # the lightest: the farthest from the rated load above them
        else:
            idx = sorted({round(i * (len(loads) - 1) / (count - 1)) for i in range(count)})
            loads = [loads[i] for i in idx]
    return [rated_Nm * t / t_c for t in loads]


@dataclass(frozen=True)
class PlannedStep:
    """One step: ``id``, ``kind`` (the function it runs), ``pair`` and keyword ``options``."""

    id: str
    kind: str
    pair: str | None = None
    options: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Plan:
    """Everything ``gearstiff run`` will compute for one case (:func:`make_plan`).

    Attributes
    ----------
    pairs : dict
        Validated pair -> role.
    rated_Nm : dict
        Pair -> rated driver torque (those that have one).
    loads_Nm : dict
        Pair -> driver torques of the FE load points.
    mesh_frequency_hz : dict
    gearbox_error : str or None
        Why the gearbox's kinematics could not be built (the per-pair steps still run).
    twins : dict
        Gear mesh -> its validated geometric twin (:func:`geometry_twins`).
    face_load_twins : dict
        The twins whose mesh misalignment and rated torque equal their twin's as well: their
        face load distribution is their twin's, so no ``face_load`` step of their own runs.
    """

    settings: Settings
    pairs: dict[str, str]
    rated_Nm: dict[str, float]
    loads_Nm: dict[str, list[float]]
    mesh_frequency_hz: dict[str, float]
    gearbox_error: str | None
    twins: dict[str, str]
    gearbox: bool
    splines: tuple[str, ...]
    #: Gear pairs with a profile modification: their TE maps (validation.te_steps).
    te_pairs: tuple[str, ...] = ()
    face_load_twins: dict[str, str] = field(default_factory=dict)

    def te_steps(self, method: str) -> list[PlannedStep]:
        """``te/METHOD/PAIR`` of every pair in ``te_pairs`` (method "fe" or "pem")."""
        from gearstiff.validation.te_steps import te_planned_steps

        return te_planned_steps(self, method)

    def dynamics_step(self, stiffness: str) -> PlannedStep:
        """``dynamics/STIFFNESS``: the steady state at the rated point, recorded over
        ``Settings.dynamics_record_window``."""
        opts: dict[str, Any] = {"stiffness": stiffness}
        if self.settings.dynamics_record_window != "lcm":
            opts["record_window"] = self.settings.dynamics_record_window
        return PlannedStep(f"dynamics/{stiffness}", "dynamics", options=opts)

    def geometry_step(self) -> PlannedStep:
        return PlannedStep("geometry", "geometry", options={"pairs": list(self.pairs)})

    def rom_steps(self) -> list[PlannedStep]:
        """``pem/PAIR`` and ``iso/PAIR`` of every validated pair."""
        out = []
        for name in self.pairs:
            # a modified pair's PEM is its loaded contact analysis, at the rated torque
            opts = ({"torque_Nm": self.rated_Nm[name]}
                    if name in self.te_pairs and name in self.rated_Nm else {})
            out += [PlannedStep(f"pem/{name}", "pem", name, opts),
                    PlannedStep(f"iso/{name}", "iso", name)]
        return out

    def fe_steps(self) -> list[PlannedStep]:
        """Every FE step, the heaviest first (spline joints model every tooth; the rated runs
        carry the h/2 study): the worker processes then finish together."""
        st = self.settings
        steps = []
        for name in self.pairs:
            rated = self.rated_Nm.get(name)
            opts = {"positions": st.fe_positions, "quality": st.fe_quality, "torque_Nm": rated}
            steps.append(PlannedStep(f"fe/{name}", "fe", name, opts))
            # the mean at a load point: no h/2 study, no PEM comparison (the rated run has both)
            steps += [PlannedStep(f"fe_load/{name}/{i}", "fe", name,
                                  {**opts, "torque_Nm": t, "study": False, "compare_pem": False})
                      for i, t in enumerate(self.loads_Nm.get(name, []))]
            steps.append(PlannedStep(f"fe_fields/{name}", "fe_fields", name,
                                     {"quality": st.fe_quality, "torque_Nm": rated}))
        steps += self.te_steps("fe")  # the FE transmission-error maps
        from gearstiff.validation.fe3d_pipeline import face_load_steps, fe3d_planned_steps

        steps += fe3d_planned_steps(self)  # 3D FE across the face width (--fe3d)
        # K_H-beta by the slice model: its 2D FE is a few seconds per pair, in the workers
        steps += face_load_steps(self)

        def weight(s: PlannedStep) -> tuple[int, int]:
            tier = {"fe": 0, "fe_fields": 2}.get(s.id.split("/")[0], 1)
            return tier, 0 if s.pair in self.splines else 1

        return sorted(steps, key=weight)

    def fit_options(self) -> dict[str, Any]:
        st = self.settings
        opts: dict[str, Any] = {"smoothing": st.fit_smoothing}
        if st.fit_harmonics is not None:
            opts["harmonics"] = st.fit_harmonics
        else:
            opts["tol_rms"] = st.fit_tol_rms
        return opts

    def step_count(self) -> int:
        """Steps of the run: geometry; pem, iso, fe, fe_fields per pair and two fits per gear
        pair (a spline joint has no curve to fit); the load points; modes and two dynamics
        runs of a gearbox; the report."""
        loads = sum(len(v) for v in self.loads_Nm.values())
        fits = 2 * sum(1 for p in self.pairs if p not in self.splines)
        speed = 0
        if self.gearbox:  # Campbell, response over speed, studies (validation.dynamics_steps)
            from gearstiff.validation.dynamics_steps import speed_step_count

            speed = speed_step_count(self.settings)
        return (1 + 4 * len(self.pairs) + fits + loads + (3 if self.gearbox else 0) + 1
                + 2 * len(self.te_pairs)  # FE and PEM TE maps
                + speed + _fe3d_count(self))


def _fe3d_count(plan: Plan) -> int:
    from gearstiff.validation.fe3d_pipeline import fe3d_step_count  # across the face width

    return fe3d_step_count(plan)


def make_plan(case: Any, settings: Settings) -> Plan:
    """The :class:`Plan` of ``case``: validated pairs, rated torques and load points.

    Raises
    ------
    GearstiffError
        ``settings.pair_torque_Nm`` for a gearbox case (whose rated torques come from its
        operating point).
    """
    st = settings
    pairs = validated_pairs(case)
    rated: dict[str, float] = {}
    mesh_f: dict[str, float] = {}
    loads: dict[str, list[float]] = {p: [] for p in pairs}
    gearbox_error = None
    all_torques: dict[str, float] = {}
    if st.pair_torque_Nm is not None:
        if case.layout is not None:
            raise GearstiffError(
                f"pair_torque_Nm = {st.pair_torque_Nm} (--torque) applies to a case of kind "
                f"'pair'; case {case.name!r} is a gearbox, whose rated torques come from its "
                f"[operating_point]")
        rated = dict.fromkeys(pairs, float(st.pair_torque_Nm))
    if case.layout is not None:
        from gearstiff.geometry.gearbox import build_gearbox

        try:
            gb = build_gearbox(case)
        except GearstiffError as exc:  # reported; the per-pair steps still run
            gearbox_error = f"{type(exc).__name__}: {one_line(exc)}"
        else:
            rated = {p: float(gb.driver_torque_Nm[p]) for p in pairs
                     if p in gb.driver_torque_Nm}
            all_torques = dict(gb.driver_torque_Nm)
            mesh_f = dict(gb.mesh_frequency_hz)
            loads = {p: load_torques(case, gb, rated[p], st.load_points) if p in rated else []
                     for p in pairs}
    twins = geometry_twins(case, list(pairs)) if case.layout is not None else {}
    from gearstiff.validation.te_steps import te_pairs  # pairs with a profile modification

    return Plan(settings=st, pairs=pairs, rated_Nm=rated, loads_Nm=loads,
                mesh_frequency_hz=mesh_f, gearbox_error=gearbox_error, twins=twins,
                gearbox=case.layout is not None, splines=tuple(case.splines),
                te_pairs=te_pairs(case, pairs),
                face_load_twins=_face_load_twins(case, twins, all_torques))


def _face_load_twins(case: Any, twins: dict[str, str], torque: Mapping[str, float]
                     ) -> dict[str, str]:
    """The geometric twins whose misalignment and rated driver torque equal their twin's
    (the gears, leads included, are equal by :func:`geometry_twins`)."""
    out = {}
    for t, o in twins.items():
        same_lead = case.pairs[t].misalignment == case.pairs[o].misalignment
        if same_lead and t in torque and o in torque and \
                abs(torque[t] - torque[o]) <= 1e-12 * abs(torque[o]):
            out[t] = o
    return out
