"""Records of the 3D FE and the slice model: what ``gearstiff fe3d --json`` prints, and the
tables the report shows (plane strain against 3D, K_H-beta beside ISO 6336-1's).

- :func:`fe3d_record`: the 3D FE of a pair (k, LTE, NLTE, load per unit face width along the
  face per tooth pair, peak, centroid, K_H-beta of the distribution, 2D plane strain and plane
  stress on the same in-plane meshes and the 3D/2D ratios), the slice model at the same
  positions (``slice``, and ``slice_vs_3d``: relative stiffness, peak ratio, centroid offset),
  ISO 6336-1 Method C's K_H-beta (``iso_k_h_beta``), and optionally the convergence check
  (``convergence``: the mid-single-zone stiffness at half every element size).
- :func:`plane_vs_3d_table`: plane strain, plane stress and 3D stiffness at mid single zone for
  several pairs, with the ratios.
- :func:`face_load_table`: K_H-beta from the slice model beside ISO 6336-1's for a pair.
"""

from __future__ import annotations

import math
from typing import Any

from gearstiff.geometry.errors import GearstiffError
from gearstiff.validation.common import finite_json

__all__ = ["face_load_table", "fe3d_record", "iso_k_h_beta", "plane_vs_3d_table",
           "slice_record"]


def _modification_kind(leads: tuple) -> str:
    ld, lv, _ = leads
    crown = any(x is not None and x.crowning_m > 0 for x in (ld, lv))
    relief = any(x is not None and x.end_relief_m > 0 for x in (ld, lv))
    if crown:
        return "crowning"
    return "end_relief" if relief else "none"


def iso_k_h_beta(case: Any, pair_name: str, leads: tuple | None = None,
                 torque_Nm: float | None = None) -> dict:
    """ISO 6336-1 Method C K_H-beta of a pair: the misalignment across the face as ``f_ma``
    (|slope| b), no separate shaft deflection, K_A = K_v = 1, before running-in; the B factors
    from the pair's lead modification (crowning, end relief or none)."""
    from gearstiff.fem.api3d import _torque, pair_leads
    from gearstiff.rom.stiffness.api import iso_stiffness
    from gearstiff.rom.stiffness.iso_face_load import iso_face_load_factor

    pair = case.pair(pair_name)
    ld = pair_leads(case, pair_name) if leads is None else tuple(leads)
    T = _torque(case, pair_name, torque_Nm)
    b = min(pair.driver.face_width, pair.driven.face_width)
    Ft = T / pair.driver.pitch_radius
    w = Ft / (b * 1e3)  # N/mm
    iso = iso_stiffness(case, pair_name, line_load_N_mm=w)
    mis = ld[2]
    f_ma = 0.0 if mis is None else abs(mis.slope) * b * 1e6
    r = iso_face_load_factor(w, iso.c_gamma_alpha_N_mm_um, f_ma, 0.0, _modification_kind(ld))
    return {"K_H_beta": r.K_H_beta, "F_beta_x_um": r.F_beta_x_um,
            "F_beta_x_min_um": r.F_beta_x_min_um, "F_beta_y_um": r.F_beta_y_um,
            "c_gamma_beta_N_mm_um": r.c_gamma_beta_N_mm_um, "line_load_N_mm": w,
            "modification": r.modification, "whole_face_in_contact": r.whole_face_in_contact,
            "method": "ISO 6336-1 Method C, f_ma = |misalignment slope| b, before running-in"}


def slice_record(res: Any) -> dict:
    """JSON-ready dict of a :class:`gearstiff.fem.api3d.SliceResult`."""
    return {
        "method": "slice", "n_slices": res.n_slices, "quality": res.quality,
        "theta_rad": res.theta_rad, "k_N_m": res.k_N_m, "lte_m": res.lte_m,
        "nlte_m": res.nlte_m, "load_share": res.load_share,
        "tooth_pairs": [list(p) for p in res.tooth_pairs], "z_m": res.z_m,
        "load_N_m": res.load_N_m, "peak_N_m": res.peak_N_m, "centroid_m": res.centroid_m,
        "k_h_beta": res.k_h_beta, "k_w_N_m2": res.k_w_N_m2, "k_s_N": res.k_s_N,
        "coupling": res.coupling, "c_harmonic_m2_N": res.c_harmonic_m2_N,
        "solve_time_s": res.solve_time_s, "setup_s": res.setup_s, "leads": res.leads,
        "source": "thin slices of the 2D FE (Ajmi and Velex 2005), Weber's Hertzian term, "
                  "coupled across the face by the semi-analytical (Fourier) influence of each "
                  "body extruded through the width (Zienkiewicz and Taylor 2000, ch. 15) with "
                  "the Kane-Mindlin (1956) thickness stretch for the uniform term",
    }


def fe3d_record(case: Any, pair_name: str, positions: int = 3, quality: str = "default",
                torque_Nm: float | None = None, leads: tuple | None = None,
                compare_slice: bool = True, compare_iso: bool = True, study: bool = False,
                n_slices: int = 40, use_cache: bool = True, progress=None) -> dict:
    """The JSON record of ``gearstiff fe3d`` (module docstring); SI units, null for
    undefined numbers."""
    from gearstiff.fem.api3d import fe3d_stiffness, slice_stiffness
    from gearstiff.fem.fe3d import get_quality3d

    if isinstance(positions, bool) or not isinstance(positions, int):
        raise GearstiffError(f"positions = {positions!r} must be an integer")
    r = fe3d_stiffness(case, pair_name, positions, quality, torque_Nm, leads,
                       use_cache=use_cache, progress=progress)
    rec: dict[str, Any] = {
        "pair": pair_name, "method": "fe3d", "quality": r.quality,
        "width_elements": r.width_elements, "torque_Nm": r.torque_Nm,
        "normal_load_N": r.normal_load_N, "theta_rad": r.theta_rad, "k_N_m": r.k_N_m,
        "lte_m": r.lte_m, "nlte_m": r.nlte_m, "load_share": r.load_share,
        "tooth_pairs": [list(p) for p in r.tooth_pairs], "z_m": r.z_m,
        "width_weights_m": r.width_weights_m, "load_N_m": r.load_N_m, "peak_N_m": r.peak_N_m,
        "centroid_m": r.centroid_m, "k_h_beta": r.k_h_beta,
        "k2d_plane_strain_N_m": r.k2d_strain_N_m, "k2d_plane_stress_N_m": r.k2d_stress_N_m,
        "ratio_3d_to_plane_strain": r.k_N_m / r.k2d_strain_N_m,
        "ratio_3d_to_plane_stress": r.k_N_m / r.k2d_stress_N_m,
        "n_dofs": list(r.n_dofs), "factor_nnz": list(r.factor_nnz), "leads": r.leads,
        "timings_s": r.timings_s,
        "failed": [{"theta_rad": t, "error": e} for t, e in r.failed],
    }
    if compare_slice:
        s = slice_stiffness(case, pair_name, list(r.theta_rad), quality, n_slices, torque_Nm,
                            leads)
        rec["slice"] = slice_record(s)
        rec["slice_vs_3d"] = {
            "k_rel_diff": (s.k_N_m - r.k_N_m) / r.k_N_m,
            "peak_ratio": s.peak_N_m / r.peak_N_m,
            "centroid_diff_m": s.centroid_m - r.centroid_m,
        }
    if compare_iso:
        rec["iso_k_h_beta"] = iso_k_h_beta(case, pair_name, leads, torque_Nm)
    if study:
        q = get_quality3d(quality)
        h2 = fe3d_stiffness(case, pair_name, [float(r.theta_rad[0])], q.scaled(0.5),
                            torque_Nm, leads, with_2d=False, use_cache=use_cache)
        rec["convergence"] = {
            "theta_rad": float(r.theta_rad[0]), "k_h_N_m": float(r.k_N_m[0]),
            "k_h2_N_m": float(h2.k_N_m[0]),
            "change_rel": abs(float(h2.k_N_m[0]) - float(r.k_N_m[0])) / float(h2.k_N_m[0]),
            "quality_h2": h2.quality, "width_elements_h2": h2.width_elements,
            "n_dofs_h2": list(h2.n_dofs),
        }
    else:
        rec["convergence"] = None
    out, _ = finite_json(rec)
    return out


def plane_vs_3d_table(case: Any, pairs: list[str] | None = None, quality: str = "default",
                      use_cache: bool = True) -> list[dict]:
    """Plane strain, plane stress and 3D stiffness at mid single zone for gear pairs of the
    case (default: every gear pair), aligned and unmodified, on the same in-plane meshes."""
    rows = []
    for name in (pairs if pairs is not None else list(case.pairs)):
        r = fe3d_record(case, name, positions=1, quality=quality, leads=(None, None, None),
                        compare_slice=False, compare_iso=False, use_cache=use_cache)
        k3, ks, kp = r["k_N_m"][0], r["k2d_plane_strain_N_m"][0], r["k2d_plane_stress_N_m"][0]
        rows.append({"pair": name, "theta_rad": r["theta_rad"][0], "k3d_N_m": k3,
                     "k_plane_strain_N_m": ks, "k_plane_stress_N_m": kp,
                     "ratio_3d_plane_strain": k3 / ks if ks else math.nan,
                     "ratio_3d_plane_stress": k3 / kp if kp else math.nan,
                     "quality": r["quality"]})
    out, _ = finite_json(rows)
    return out


def face_load_table(case: Any, pair_name: str, quality: str = "default",
                    n_slices: int = 40, torque_Nm: float | None = None,
                    leads: tuple | None = None) -> dict:
    """K_H-beta at mid single zone from the slice model beside ISO 6336-1 Method C's."""
    from gearstiff.fem.api3d import slice_stiffness

    s = slice_stiffness(case, pair_name, 1, quality, n_slices, torque_Nm, leads)
    iso = iso_k_h_beta(case, pair_name, leads, torque_Nm)
    out, _ = finite_json({"pair": pair_name, "theta_rad": s.theta_rad[0],
                          "k_h_beta_slice": float(s.k_h_beta[0]),
                          "k_h_beta_iso": iso["K_H_beta"], "iso": iso, "leads": s.leads,
                          "load_N_m": s.load_N_m[0], "z_m": s.z_m})
    return out
