"""Case-level entry points of the 3D FE and the slice model (across the face width).

- :func:`fe3d_stiffness`: the 3D FE of a pair at a few positions (:mod:`gearstiff.fem.fe3d`):
  k, LTE, NLTE, load per unit face width along the face per tooth pair, K_H-beta of the
  distribution, and the 2D plane-strain and plane-stress stiffness on the same in-plane meshes.
- :func:`slice_stiffness`: the slice model (:mod:`gearstiff.fem.slice`) at the same positions,
  from the 2D FE; milliseconds per position once the 2D data are there.
- :func:`export_fe3d_fields`: VTU files of the 3D displacement and stress fields of one position.

Lead modifications and the misalignment come from the case (``gears.*.lead_crowning_um``,
``gears.*.end_relief``, ``pairs.*.misalignment``) unless given. Results are cached on disk by
their inputs and the source of the code (:func:`gearstiff.geometry.cache.cached`, folder
``fe3d``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gearstiff.geometry.cache import cached
from gearstiff.geometry.errors import GearstiffError

__all__ = ["Fe3dResult", "SliceResult", "export_fe3d_fields", "fe3d_positions",
           "fe3d_stiffness", "pair_leads", "render_fe3d_png", "slice_stiffness"]


def pair_leads(case: Any, pair_name: str) -> tuple:
    """(driver lead, driven lead, misalignment) of a gear pair of the case (None where absent)."""
    if pair_name in case.splines:
        raise GearstiffError(f"pair {pair_name!r} is a spline joint: the 3D FE and the slice "
                             "model are for gear pairs")
    case.pair(pair_name)  # names the valid pairs when unknown
    p = case.pairs[pair_name]
    return (getattr(case.gears[p.driver], "lead", None),
            getattr(case.gears[p.driven], "lead", None), p.misalignment)


def fe3d_positions(pair, positions: int | Sequence[float]) -> np.ndarray:
    """Driver rotations (rad): a count n gives the middle of the first single-contact zone and
    n - 1 more at equal steps of the mesh period from it; a sequence is taken as given."""
    if isinstance(positions, bool):
        raise GearstiffError(f"positions = {positions!r} must be a count or angles (rad)")
    if isinstance(positions, int | np.integer):
        if not 1 <= int(positions) <= 48:
            raise GearstiffError(f"positions = {positions} must be between 1 and 48")
        zones = tuple(pair.single_zones)
        start = 0.5 * (zones[0][0] + zones[0][1]) if zones else 0.0
        p = pair.mesh_period
        return np.mod(start + p * np.arange(int(positions)) / int(positions), p)
    th = np.asarray(list(positions), dtype=float).ravel()
    if th.size == 0 or not np.all(np.isfinite(th)):
        raise GearstiffError(f"positions = {positions!r} must be finite angles (rad)")
    return th


@dataclass(frozen=True, eq=False)
class Fe3dResult:
    """3D FE of a pair at a few positions (arrays: one row per position).

    Attributes
    ----------
    pair_name : str
    torque_Nm, normal_load_N : float
    theta_rad : ndarray (n,)
    k_N_m, lte_m, nlte_m : ndarray (n,)
    load_share : ndarray (n, n_pairs)
    tooth_pairs : tuple of (int, int)
    z_m : ndarray (n_z,)
        Width nodes of the common face, m from mid-face.
    width_weights_m : ndarray (n_z,)
    load_N_m : ndarray (n, n_pairs, n_z)
        Load per unit face width along the face per tooth pair, N/m.
    peak_N_m, centroid_m, k_h_beta : ndarray (n,)
        Largest load per unit width, load centroid (m from mid-face), peak over mean.
    k2d_strain_N_m, k2d_stress_N_m : ndarray (n,)
        The 2D FE on the same in-plane meshes (plane strain, plane stress).
    quality : str
    width_elements : int
    n_dofs : tuple of int
    factor_nnz : tuple of int
    leads : dict
    timings_s : dict
    """

    pair_name: str
    torque_Nm: float
    normal_load_N: float
    theta_rad: np.ndarray
    k_N_m: np.ndarray
    lte_m: np.ndarray
    nlte_m: np.ndarray
    load_share: np.ndarray
    tooth_pairs: tuple
    z_m: np.ndarray
    width_weights_m: np.ndarray
    load_N_m: np.ndarray
    peak_N_m: np.ndarray
    centroid_m: np.ndarray
    k_h_beta: np.ndarray
    k2d_strain_N_m: np.ndarray
    k2d_stress_N_m: np.ndarray
    quality: str
    width_elements: int
    n_dofs: tuple
    factor_nnz: tuple
    leads: dict
    timings_s: dict = field(default_factory=dict)
    failed: tuple = ()


@dataclass(frozen=True, eq=False)
class SliceResult:
    """Slice model of a pair at a few positions (the fields of :class:`Fe3dResult` it has).

    ``solve_time_s`` is the slice solve per position (the 2D data excluded), ``setup_s`` the
    2D data of each position (2D FE solves, the face-width harmonics and the shear-layer
    problems). ``coupling`` says how the slices were coupled (:data:`gearstiff.fem.slice.
    COUPLINGS`); ``k_w_N_m2`` and ``k_s_N`` are the Pasternak data, ``c_harmonic_m2_N`` the
    structural compliance per term of the face-width series (positions, pairs, bodies, terms).
    """

    pair_name: str
    torque_Nm: float
    theta_rad: np.ndarray
    k_N_m: np.ndarray
    lte_m: np.ndarray
    nlte_m: np.ndarray
    load_share: np.ndarray
    tooth_pairs: tuple
    z_m: np.ndarray
    load_N_m: np.ndarray
    peak_N_m: np.ndarray
    centroid_m: np.ndarray
    k_h_beta: np.ndarray
    k_w_N_m2: np.ndarray
    k_s_N: np.ndarray
    n_slices: int
    quality: str
    solve_time_s: np.ndarray
    setup_s: np.ndarray
    leads: dict
    coupling: str = "fourier"
    c_harmonic_m2_N: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 2, 1)))


def _lead_record(leads: tuple) -> dict:
    ld, lv, mis = leads

    def lead(x):
        return None if x is None else {"crowning_m": x.crowning_m, "end_relief_m": x.end_relief_m,
                                       "end_relief_length_m": x.end_relief_length_m}

    return {"driver": lead(ld), "driven": lead(lv),
            "misalignment": None if mis is None else {"slope": mis.slope,
                                                      "offset_m": mis.offset_m}}


def _torque(case, pair_name, torque_Nm):
    from gearstiff.geometry.gearbox import rated_torque_Nm

    T = rated_torque_Nm(case, pair_name) if torque_Nm is None else torque_Nm
    if not (isinstance(T, int | float) and math.isfinite(T) and T > 0):
        raise GearstiffError(f"torque_Nm = {T!r} N m must be finite and > 0")
    return float(T)


def fe3d_stiffness(case: Any, pair_name: str, positions: int | Sequence[float] = 3,
                   quality: str = "default", torque_Nm: float | None = None,
                   leads: tuple | None = None, band_over_b: float = 5.0,
                   with_2d: bool = True, use_cache: bool = True,
                   progress: Callable[[str], None] | None = None) -> Fe3dResult:
    """3D FE of pair ``pair_name`` of ``case`` at a few positions.

    Parameters
    ----------
    case : gearstiff.geometry.case.Case
    pair_name : str
    positions : int or sequence of float
        See :func:`fe3d_positions` (default 3: mid single zone and two more).
    quality : {"coarse", "default", "fine"} or Quality3D
        :data:`gearstiff.fem.fe3d.QUALITIES_3D`.
    torque_Nm : float, optional
        Default: the case's rated driver torque of the mesh.
    leads : tuple, optional
        (driver LeadModification, driven LeadModification, Misalignment); default the case's.
    band_over_b : float
    with_2d : bool
        Also solve the 2D FE (plane strain and plane stress) on the same in-plane meshes.
    use_cache : bool
    progress : callable, optional
        Called with a short label after each step.
    """
    from gearstiff.fem.fe3d import get_quality3d
    from gearstiff.fem.twobody import pair_key

    pair = case.pair(pair_name)
    ld = pair_leads(case, pair_name) if leads is None else tuple(leads)
    T = _torque(case, pair_name, torque_Nm)
    th = fe3d_positions(pair, positions)
    q = get_quality3d(quality)
    return _fe3d(pair, case.material, T, th, q, ld, float(band_over_b), bool(with_2d),
                 pair_key(pair), progress, use_cache=use_cache)


@cached("fe3d", ignore=("pair", "progress"),
        key=lambda pair, material, T, th, q, ld, band, with_2d, pkey: {
            "pair": pkey, "material": material, "T": T, "theta": th, "q": q, "leads": ld,
            "band": band, "with_2d": with_2d})
def _fe3d(pair, material, T, th, q, ld, band, with_2d, pkey, progress=None) -> Fe3dResult:
    from gearstiff.fem.fe3d import build_fe3d_model, plane_reference

    t0 = time.perf_counter()
    model = build_fe3d_model(pair, material, T, th, q, ld[0], ld[1], ld[2], band_over_b=band,
                             progress=progress)
    rows, failed = [], []
    t1 = time.perf_counter()
    for t in th:
        try:
            rows.append(model.solve(float(t)))
        except GearstiffError as exc:
            failed.append((float(t), f"{type(exc).__name__}: {exc}"))
    t_pos = time.perf_counter() - t1
    if not rows:
        raise GearstiffError(f"every position failed: {failed[0][1]}")
    k2s = np.full(len(rows), np.nan)
    k2p = np.full(len(rows), np.nan)
    t2 = time.perf_counter()
    if with_2d:
        for i, r in enumerate(rows):
            k2s[i] = plane_reference(model, r.theta, "strain").k
            k2p[i] = plane_reference(model, r.theta, "stress").k
    return _collect(pair, model, rows, failed, T, q, ld, k2s, k2p,
                    dict(model.timings, positions_s=t_pos, plane_2d_s=time.perf_counter() - t2,
                         total_s=time.perf_counter() - t0))


def _peak_over_mean(load: np.ndarray, w: np.ndarray) -> float:
    """K_H-beta of one position: the largest load per unit width over each loaded pair's mean
    (the definition of ISO 6336-1's face load factor)."""
    out = []
    for q in load:
        tot = float(q @ w)
        if tot > 0:
            out.append(float(q.max()) / (tot / float(w.sum())))
    return max(out) if out else float("nan")


def _collect(pair, model, rows, failed, T, q, ld, k2s, k2p, timings) -> Fe3dResult:
    w = model.width_weights_m
    return Fe3dResult(
        pair_name=getattr(pair, "name", ""), torque_Nm=T,
        normal_load_N=T / pair.driver.base_radius,
        theta_rad=np.array([r.theta for r in rows]), k_N_m=np.array([r.k for r in rows]),
        lte_m=np.array([r.lte for r in rows]), nlte_m=np.array([r.nlte for r in rows]),
        load_share=np.array([r.share for r in rows]), tooth_pairs=tuple(model.tooth_pairs),
        z_m=rows[0].z_m, width_weights_m=w, load_N_m=np.array([r.load_N_m for r in rows]),
        peak_N_m=np.array([r.peak_N_m for r in rows]),
        centroid_m=np.array([r.centroid_m for r in rows]),
        k_h_beta=np.array([_peak_over_mean(r.load_N_m, w) for r in rows]),
        k2d_strain_N_m=k2s, k2d_stress_N_m=k2p, quality=q.name,
        width_elements=q.width_elements,
        n_dofs=(model.driver.n_dofs, model.driven.n_dofs),
        factor_nnz=(model.driver.nnz_L, model.driven.nnz_L), leads=_lead_record(ld),
        timings_s=timings, failed=tuple(failed))


def slice_stiffness(case: Any, pair_name: str, positions: int | Sequence[float] = 3,
                    quality: str = "default", n_slices: int = 40,
                    torque_Nm: float | None = None, leads: tuple | None = None,
                    coupling: str = "fourier") -> SliceResult:
    """Slice model of pair ``pair_name`` at the positions of :func:`fe3d_positions`.

    The 2D plane-strain FE is built at the in-plane quality of the 3D level ``quality`` (the
    same meshes as :func:`fe3d_stiffness`), in this process.
    """
    from gearstiff.fem.fe3d import get_quality3d
    from gearstiff.fem.slice import slice_position
    from gearstiff.fem.twobody import build_contact_model

    pair = case.pair(pair_name)
    ld = pair_leads(case, pair_name) if leads is None else tuple(leads)
    T = _torque(case, pair_name, torque_Nm)
    th = fe3d_positions(pair, positions)
    q = get_quality3d(quality)
    model2d = build_contact_model(pair, case.material, T, th, q.plane, "strain",
                                  observe=False, processes=1)
    rows, setup, solve_t, harm = [], [], [], []
    for t in th:
        t0 = time.perf_counter()
        sm = slice_position(model2d, float(t), T)
        setup.append(time.perf_counter() - t0)
        r = sm.solve(n_slices, ld[0], ld[1], ld[2], coupling=coupling)
        solve_t.append(r.solve_time_s)
        rows.append(r)
        harm.append(sm.c_harmonic_m2_N)
    w = np.full(int(n_slices), face_width_common(pair) / int(n_slices))
    return SliceResult(
        pair_name=pair_name, torque_Nm=T, theta_rad=th, k_N_m=np.array([r.k for r in rows]),
        lte_m=np.array([r.lte for r in rows]), nlte_m=np.array([r.nlte for r in rows]),
        load_share=np.array([r.share for r in rows]), tooth_pairs=tuple(model2d.tooth_pairs),
        z_m=rows[0].z_m, load_N_m=np.array([r.load_N_m for r in rows]),
        peak_N_m=np.array([r.peak_N_m for r in rows]),
        centroid_m=np.array([r.centroid_m for r in rows]),
        k_h_beta=np.array([_peak_over_mean(r.load_N_m, w) for r in rows]),
        k_w_N_m2=np.array([r.k_w_N_m2 for r in rows]), k_s_N=np.array([r.k_s_N for r in rows]),
        n_slices=int(n_slices), quality=q.name, solve_time_s=np.array(solve_t),
        setup_s=np.array(setup), leads=_lead_record(ld), coupling=coupling,
        c_harmonic_m2_N=np.array(harm))


def face_width_common(pair) -> float:
    """The common (narrower) face width of a pair, m."""
    return float(min(pair.driver.face_width, pair.driven.face_width))


def export_fe3d_fields(case: Any, pair_name: str, out_dir: Any, quality: str = "coarse",
                       theta_rad: float | None = None, torque_Nm: float | None = None,
                       leads: tuple | None = None, stem: str | None = None) -> list:
    """Solve one position of the 3D model and write a VTU file per body (linear wedges at the
    vertices: ``displacement`` (m), ``von_mises_Pa``, ``max_principal_Pa`` and the six stress
    components, Pa), in the pair frame. Returns the paths written.

    The model keeps its factorisations for this (about three times the memory of a
    condensation-only build: use a coarse quality).
    """
    from pathlib import Path

    import meshio

    from gearstiff.fem.elasticity3d import principal_max3d, von_mises3d
    from gearstiff.fem.fe3d import build_fe3d_model, rot2

    pair = case.pair(pair_name)
    ld = pair_leads(case, pair_name) if leads is None else tuple(leads)
    T = _torque(case, pair_name, torque_Nm)
    th = float(fe3d_positions(pair, 1)[0]) if theta_rad is None else float(theta_rad)
    if not math.isfinite(th):
        raise GearstiffError(f"theta_rad = {theta_rad!r} must be finite")
    model = build_fe3d_model(pair, case.material, T, [th], quality, ld[0], ld[1], ld[2],
                             keep_factors=True)
    sol = model.solve(th, with_fields=True)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    b1, b2 = sol.placement
    for label, body, u, ang, off in (("driver", model.driver, sol.u_driver, b1, (0.0, 0.0)),
                                     ("driven", model.driven, sol.u_driven, b2,
                                      (pair.center_distance, 0.0))):
        f = body.mirrored.vertex_fields(u)
        pts = f["points"].copy()
        pts[:, :2] = rot2(pts[:, :2], ang) + np.asarray(off)
        disp = f["displacement"].copy()
        disp[:, :2] = rot2(disp[:, :2], ang)
        st = f["stress"]
        # in-plane rotation of the stress tensor into the pair frame
        c, s_ = math.cos(ang), math.sin(ang)
        R = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
        Tn = np.zeros((st.shape[0], 3, 3))
        for (i, j), col in {(0, 0): 0, (1, 1): 1, (2, 2): 2, (1, 2): 3, (0, 2): 4,
                            (0, 1): 5}.items():
            Tn[:, i, j] = Tn[:, j, i] = st[:, col]
        Tw = R @ Tn @ R.T
        sw = np.stack([Tw[:, 0, 0], Tw[:, 1, 1], Tw[:, 2, 2], Tw[:, 1, 2], Tw[:, 0, 2],
                       Tw[:, 0, 1]], axis=1)
        data = {"displacement": disp, "von_mises_Pa": von_mises3d(sw),
                "max_principal_Pa": principal_max3d(sw)}
        for name, col in zip(("xx", "yy", "zz", "yz", "xz", "xy"), range(6), strict=True):
            data[f"sigma_{name}_Pa"] = sw[:, col]
        path = out / f"{stem or 'fe3d_' + pair_name}_{label}.vtu"
        meshio.write(path, meshio.Mesh(pts, [("wedge", f["cells"])], point_data=data))
        files.append(path)
    return files


def render_fe3d_png(case: Any, pair_name: str, vtu_files: Sequence[Any], path: Any,
                    span_modules: float = 4.0) -> Any:
    """An off-screen picture (PNG) of the von Mises stress of the 3D fields around the mesh
    zone, from the VTU files of :func:`export_fe3d_fields`. Returns the path."""
    from pathlib import Path

    import pyvista as pv

    pair = case.pair(pair_name)
    t1, d = pair.line_of_action
    mid = t1 + 0.5 * (pair.path_start + pair.path_end) * d
    span = span_modules * pair.driver.module
    b = 0.5 * face_width_common(pair)
    box = (mid[0] - span, mid[0] + span, mid[1] - span, mid[1] + span, -b, b)
    pv.OFF_SCREEN = True
    pl = pv.Plotter(off_screen=True, window_size=(1200, 900))
    vmax = 0.0
    grids = []
    for f in vtu_files:
        g = pv.read(str(f)).clip_box(box, invert=False)
        if g.n_points == 0:
            continue
        g.point_data["von Mises [MPa]"] = g.point_data["von_mises_Pa"] / 1e6
        vmax = max(vmax, float(np.percentile(g.point_data["von Mises [MPa]"], 99.5)))
        grids.append(g)
    if not grids:
        raise GearstiffError("the VTU files have no points near the mesh zone")
    for g in grids:
        pl.add_mesh(g, scalars="von Mises [MPa]", cmap="turbo", clim=(0.0, vmax))
    c = (mid[0], mid[1], 0.0)
    pl.camera_position = [(mid[0] + 2.5 * span, mid[1] - 1.5 * span, 3.0 * span), c,
                          (0.0, 0.0, 1.0)]
    pl.add_text(f"{pair_name}: von Mises stress, 3D FE", font_size=10)
    out = Path(path)
    pl.screenshot(str(out))
    pl.close()
    return out
