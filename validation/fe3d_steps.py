"""Pipeline steps across the face width: K_H-beta by the slice model, plane strain against 3D,
and the 3D stress fields.

- ``face_load/PAIR`` (:func:`face_load_step`, every gear pair of the case, every run): the
  face load factor K_H-beta = peak over mean load per unit face width at mid single zone from
  the slice model (:mod:`gearstiff.fem.slice`: 2D plane-strain FE slices, Weber's Hertzian
  term, coupled by each body's semi-analytical face-width harmonics with the Kane-Mindlin
  thickness stretch) with the case's lead modifications and misalignment, beside
  ISO 6336-1 Method C's (:func:`gearstiff.validation.fe3d_records.iso_k_h_beta`); and both
  again under ISO 6336-1's default mesh misalignment ``f_ma = 1.0 f_Hbeta`` (ISO 6336-1:2006,
  7.6.3, gears without provision for adjustment), ``f_Hbeta`` the helix slope deviation of
  ISO 1328-1 (:func:`helix_slope_deviation_um`) for the accuracy grade
  :data:`ACCURACY_GRADE` (the case states none), applied to the slice model as the slope
  ``f_ma / b`` of a misalignment in the plane of action (:mod:`gearstiff.geometry.lead`).
- ``fe3d/PAIR`` (:func:`fe3d_step`, every validated gear pair, ``Settings.fe3d``): the 3D FE
  (:func:`gearstiff.fem.fe3d.build_fe3d_model`) at the mid-single-zone position at the 3D
  quality :data:`FE3D_QUALITY`, aligned and unmodified, beside the 2D FE in plane strain and
  in plane stress on the same in-plane meshes (:func:`gearstiff.fem.fe3d.plane_reference`),
  the 3D/2D ratios, and the 3D K_H-beta with the case's leads and under the default mesh
  misalignment (the same model, solved again: the contact QP only).
- ``fe3d_fields/PAIR`` (:func:`fe3d_fields_step`, one pair, ``Settings.fe3d``): VTU files of
  the 3D displacement and stress fields at mid single zone
  (:func:`gearstiff.fem.api3d.export_fe3d_fields`) and pictures of the von Mises stress
  (:func:`gearstiff.validation.fe3d_figures.render_stress_views`).

Why :data:`FE3D_QUALITY` = ``"coarse"`` (coarse in-plane sizes, 4 quadratic elements across the
face): on the reference sun-planet pair, doubling the width elements (the ``default`` level)
changed the mid-single-zone 3D stiffness by 0.05 % (332.87 -> 332.70 MN/m; 31 s and 1.4 GB
against 127 s and 3.8 GB, load average 2.3-5.5 on 2 shared cores); the in-plane mesh is the 2D
FE's ``coarse`` one, within 0.65 % of ``default`` on that pair, and the 3D/2D ratios share it,
so their in-plane error largely cancels. Each ``fe3d`` record carries its build and solve
times, its degrees of freedom and the worker's peak memory.
"""

from __future__ import annotations

import math
import resource
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from gearstiff.geometry.errors import GearstiffError

__all__ = ["ACCURACY_GRADE", "FE3D_QUALITY", "N_SLICES", "default_misalignment",
           "face_load_step", "fe3d_fields_step", "fe3d_step", "helix_slope_deviation_um"]

#: 3D quality of the pipeline's 3D steps (module docstring: why).
FE3D_QUALITY = "coarse"
#: Slices across the face of the slice model.
N_SLICES = 40
#: ISO 1328-1 accuracy grade assumed for ISO 6336-1's default mesh misalignment (the case
#: gives none; grade 5 is usual for ground aerospace gears).
ACCURACY_GRADE = 5


def helix_slope_deviation_um(d_m: float, b_m: float, grade: int = ACCURACY_GRADE) -> float:
    """Helix slope deviation f_Hbeta of ISO 1328-1, um.

    ISO 1328-1:1995, Annex B (unchanged in ISO 1328-1:2013): at grade 5
    ``f_Hbeta5 = 0.07 sqrt(d) + 0.45 sqrt(b) + 3`` (d, b in mm, um), times ``2^((Q - 5) / 2)``
    for grade Q; the standard's rounding of the tabulated values is not applied.
    """
    if isinstance(grade, bool) or not isinstance(grade, int) or not 1 <= grade <= 11:
        raise GearstiffError(f"grade = {grade!r} must be an ISO 1328-1 accuracy grade 1..11")
    d, b = float(d_m) * 1e3, float(b_m) * 1e3
    if not (math.isfinite(d) and d > 0 and math.isfinite(b) and b > 0):
        raise GearstiffError(f"d_m = {d_m!r} and b_m = {b_m!r} must be finite and > 0")
    return (0.07 * math.sqrt(d) + 0.45 * math.sqrt(b) + 3.0) * 2.0 ** ((grade - 5) / 2.0)


def default_misalignment(case: Any, pair_name: str, grade: int = ACCURACY_GRADE) -> dict:
    """ISO 6336-1's default mesh misalignment of a pair: ``f_ma = 1.0 f_Hbeta`` (ISO 6336-1:2006,
    7.6.3, no provision for adjustment), f_Hbeta of the gear with the larger reference
    diameter (the larger tolerance) over the common face width; returned with the slope
    ``f_ma / b`` the slice model and the 3D FE take it as."""
    pair = case.pair(pair_name)
    b = min(pair.driver.face_width, pair.driven.face_width)
    d = max(2.0 * pair.driver.pitch_radius, 2.0 * pair.driven.pitch_radius)
    f = helix_slope_deviation_um(d, b, grade)
    return {"accuracy_grade": grade, "f_H_beta_um": f, "f_ma_um": f, "d_m": d,
            "face_width_m": b, "slope": f * 1e-6 / b,
            "rule": "f_ma = 1.0 f_Hbeta (ISO 6336-1:2006 7.6.3, no provision for adjustment), "
                    f"f_Hbeta of ISO 1328-1 grade {grade} for the larger gear"}


def _torque(case: Any, pair_name: str, torque_Nm: float | None) -> float:
    from gearstiff.fem.api3d import _torque as check

    return check(case, pair_name, torque_Nm)


def _mid_single_zone(pair: Any) -> float:
    from gearstiff.fem.api3d import fe3d_positions

    return float(fe3d_positions(pair, 1)[0])


def _leads_with(leads: tuple, slope: float) -> tuple:
    from gearstiff.geometry.lead import Misalignment

    return (leads[0], leads[1], Misalignment(slope))


def _peak_over_mean(load_N_m: np.ndarray, weights_m: np.ndarray) -> float:
    from gearstiff.rom.stiffness.iso_face_load import face_load_factor_from_distribution

    return face_load_factor_from_distribution(load_N_m, np.arange(load_N_m.shape[-1]),
                                              weights_m)


def face_load_step(case: Any, out_dir: Path, pair: str, upstream: Mapping[str, Any],
                   torque_Nm: float | None = None, quality: str = FE3D_QUALITY,
                   n_slices: int = N_SLICES, grade: int = ACCURACY_GRADE) -> tuple[dict, dict]:
    """Pipeline step ``face_load/PAIR``: K_H-beta by the slice model and by ISO 6336-1 Method
    C at mid single zone, with the case's leads (``case``) and under ISO 6336-1's default mesh
    misalignment (``iso_default``), module docstring. The 2D FE of the slice model is solved
    once; each lead set is one slice solve."""
    from gearstiff.fem.api3d import _lead_record, pair_leads
    from gearstiff.fem.fe3d import get_quality3d
    from gearstiff.fem.slice import slice_position
    from gearstiff.fem.twobody import build_contact_model
    from gearstiff.validation.fe3d_records import iso_k_h_beta

    gp = case.pair(pair)
    leads = pair_leads(case, pair)
    T = _torque(case, pair, torque_Nm)
    theta = _mid_single_zone(gp)
    q = get_quality3d(quality)
    t0 = time.perf_counter()
    model2d = build_contact_model(gp, case.material, T, np.array([theta]), q.plane, "strain",
                                  observe=False, processes=1)
    sm = slice_position(model2d, theta, T)
    setup = time.perf_counter() - t0
    dm = default_misalignment(case, pair, grade)
    rec: dict[str, Any] = {
        "pair": pair, "theta_rad": theta, "torque_Nm": T, "quality": q.name,
        "n_slices": int(n_slices), "slice_setup_s": setup,
        "case_misalignment": leads[2] is not None,
        "default_misalignment": dm,
    }
    w = np.full(int(n_slices), sm.face_width_m / int(n_slices))
    for key, ld in (("case", leads), ("iso_default", _leads_with(leads, dm["slope"]))):
        s = sm.solve(int(n_slices), ld[0], ld[1], ld[2])
        iso = iso_k_h_beta(case, pair, ld, T)
        rec[key] = {"leads": _lead_record(ld), "k_h_beta_slice": _peak_over_mean(s.load_N_m, w),
                    "k_h_beta_iso": iso["K_H_beta"], "iso": iso, "k_N_m": s.k,
                    "peak_N_m": s.peak_N_m, "centroid_m": s.centroid_m,
                    "load_N_m": s.load_N_m.sum(axis=0), "solve_time_s": s.solve_time_s}
        rec[key]["slice_over_iso"] = rec[key]["k_h_beta_slice"] / iso["K_H_beta"]
    rec["z_m"] = sm.solve(int(n_slices)).z_m
    rec["note"] = ("K_H-beta = peak over mean load per unit face width of the most loaded tooth "
                   "pair; the slice model with the misalignment as a slope in the plane of "
                   "action; ISO 6336-1 Method C with f_ma = |slope| b, f_sh = 0, K_A = K_v = 1, "
                   "before running-in")
    return _json(rec), {}


def fe3d_step(case: Any, out_dir: Path, pair: str, upstream: Mapping[str, Any],
              torque_Nm: float | None = None, quality: str = FE3D_QUALITY,
              grade: int = ACCURACY_GRADE) -> tuple[dict, dict]:
    """Pipeline step ``fe3d/PAIR``: 3D FE at mid single zone against the 2D FE in plane strain
    and plane stress on the same in-plane meshes, and the 3D K_H-beta (module docstring)."""
    from gearstiff.fem.api3d import _lead_record, pair_leads
    from gearstiff.fem.fe3d import build_fe3d_model, get_quality3d, plane_reference

    gp = case.pair(pair)
    leads = pair_leads(case, pair)
    T = _torque(case, pair, torque_Nm)
    theta = _mid_single_zone(gp)
    q = get_quality3d(quality)
    t0 = time.perf_counter()
    model = build_fe3d_model(gp, case.material, T, [theta], q, None, None, None)
    build = time.perf_counter() - t0
    t1 = time.perf_counter()
    flat = model.solve(theta)
    solve = time.perf_counter() - t1
    t2 = time.perf_counter()
    k_strain = float(plane_reference(model, theta, "strain").k)
    k_stress = float(plane_reference(model, theta, "stress").k)
    plane_s = time.perf_counter() - t2
    w = model.width_weights_m
    dm = default_misalignment(case, pair, grade)
    rec: dict[str, Any] = {
        "pair": pair, "theta_rad": theta, "torque_Nm": T, "quality": q.name,
        "width_elements": q.width_elements, "n_dofs": [int(model.driver.n_dofs),
                                                       int(model.driven.n_dofs)],
        "k3d_N_m": flat.k, "k_plane_strain_N_m": k_strain, "k_plane_stress_N_m": k_stress,
        "ratio_3d_plane_strain": flat.k / k_strain, "ratio_3d_plane_stress": flat.k / k_stress,
        "between_plane_stress_and_strain": bool(k_stress < flat.k < k_strain),
        "z_m": flat.z_m, "width_weights_m": w,
        "aligned": {"k_h_beta": _peak_over_mean(flat.load_N_m, w),
                    "load_N_m": flat.load_N_m.sum(axis=0)},
        "default_misalignment": dm,
        "timings_s": {"build_s": build, "solve_s": solve, "plane_2d_s": plane_s,
                      "total_s": time.perf_counter() - t0, **dict(model.timings)},
        "worker_peak_rss_GB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20,
    }
    for key, ld in (("case", leads), ("iso_default", _leads_with(leads, dm["slope"]))):
        model.leads = ld
        try:
            s = model.solve(theta)
        finally:
            model.leads = (None, None, None)
        rec[key] = {"leads": _lead_record(ld), "k_N_m": s.k,
                    "k_h_beta": _peak_over_mean(s.load_N_m, w), "peak_N_m": s.peak_N_m,
                    "centroid_m": s.centroid_m, "load_N_m": s.load_N_m.sum(axis=0)}
    return _json(rec), {}


def fe3d_fields_step(case: Any, out_dir: Path, pair: str, upstream: Mapping[str, Any],
                     torque_Nm: float | None = None, quality: str = FE3D_QUALITY
                     ) -> tuple[dict, dict]:
    """Pipeline step ``fe3d_fields/PAIR``: VTU files of the 3D fields at mid single zone
    (aligned, unmodified) and PNG pictures of the von Mises stress; files labelled
    ``vtu:<name>`` and ``png:<view>``."""
    from gearstiff.fem.api3d import export_fe3d_fields
    from gearstiff.validation.fe3d_figures import render_stress_views

    gp = case.pair(pair)
    T = _torque(case, pair, torque_Nm)
    theta = _mid_single_zone(gp)
    t0 = time.perf_counter()
    vtus = export_fe3d_fields(case, pair, out_dir, quality=quality, theta_rad=theta,
                              torque_Nm=T, leads=(None, None, None))
    t1 = time.perf_counter()
    pngs = render_stress_views(case, pair, vtus, out_dir,
                               title=f"{pair}, T = {T:.4g} N m, theta = {theta:.4g} rad")
    files = {f"vtu:{p.name}": str(Path(p).relative_to(out_dir)) for p in vtus}
    files |= {f"png:{view}": str(Path(p).relative_to(out_dir)) for view, p in pngs.items()}
    return {"pair": pair, "theta_rad": theta, "torque_Nm": T,
            "quality": getattr(quality, "name", quality), "export_s": t1 - t0,
            "render_s": time.perf_counter() - t1, "views": sorted(pngs)}, files


def _json(rec: dict) -> dict:
    from gearstiff.validation.common import finite_json

    out, _ = finite_json(rec)
    return out
