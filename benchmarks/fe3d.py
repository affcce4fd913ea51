"""3D FE and slice model of the reference sun-planet pair: figures, time and memory.

Run: ``.venv/bin/python benchmarks/fe3d.py`` (about 20-40 minutes on a shared 2-core machine);
``--only default`` reruns that section alone and keeps the others of the record, each section
stating the commit it was measured at.
Every figure runs in a fresh interpreter with a fresh ``GEARSTIFF_CACHE`` temporary folder (no
mesh or result reused) and records its wall time, its peak resident memory
(``resource.getrusage``) and ``os.getloadavg()`` at its start and end (the machine is shared).

- ``default``: :func:`gearstiff.fem.fe3d.build_fe3d_model` at the ``default`` 3D quality for
  three positions (mid single zone and two more), solved aligned and unmodified, with 20 um of
  lead crowning on the sun, and with a misalignment of 10 um over the 20 mm face
  (0.5 um/mm); the 2D FE (plane strain and plane stress) on the same in-plane meshes; the slice
  model at the same positions with the same leads (:mod:`gearstiff.fem.slice`), its time per
  position, with its default face-width series coupling and, as the baseline of the same run,
  with the Pasternak shear layer (``pasternak``); the uniformity of the aligned load away from
  one module at each end.
- ``convergence``: the mid-single-zone stiffness at the 3D ``coarse`` level (coarse in-plane,
  4 width elements), with the width elements doubled (= ``default``), with the in-plane sizes
  halved (default in-plane, 4 width elements), and from the test mesh (twice coarse in-plane,
  4 width elements) to ``default`` (every size halved).
- ``factorisation`` (baseline of the solver choice, same run): one half body (coarse in-plane,
  2 width elements per half) factorised by the block-ordered SuperLU the 3D bodies use, by
  SuperLU with its own ordering, and by CHOLMOD (``cholespy``); and the 2D FE at the same
  positions (:func:`gearstiff.fem.api.fe_stiffness`, coarse, no study) as a yardstick.

Results go to ``benchmarks/results/fe3d.json``.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results" / "fe3d.json"
PY = sys.executable

_PRELUDE = r"""
import json, os, resource, sys, time
import numpy as np
from gearstiff.geometry.case import default_case
from gearstiff.geometry.gearbox import rated_torque_Nm
from gearstiff.geometry.lead import LeadModification, Misalignment
from gearstiff.fem.convergence import QUALITIES
from gearstiff.fem.fe3d import Quality3D, QUALITIES_3D, build_fe3d_model, plane_reference
from gearstiff.fem.api3d import fe3d_positions
case = default_case()
pair = case.pair("sun_planet")
T = rated_torque_Nm(case, "sun_planet")
LEADS = {"aligned": (None, None, None), "crowning_20um": (LeadModification(20e-6), None, None),
         "misalignment_10um_20mm": (None, None, Misalignment(0.5e-3))}
def rss_gb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
"""

_DEFAULT = _PRELUDE + r"""
from gearstiff.fem.slice import slice_position
from gearstiff.fem.twobody import assemble_contact_model
th = fe3d_positions(pair, 3)
t0 = time.perf_counter()
m = build_fe3d_model(pair, case.material, T, th, "default")
build = time.perf_counter() - t0
gA, gB = m.meta2d["bodies_2d"]
meta = {k: v for k, v in m.meta2d.items() if k not in ("specs", "bodies_2d")}
m2 = assemble_contact_model(pair, gA, gB, meta)
out = {"build_s": build, "timings_s": m.timings, "n_dofs": [m.driver.n_dofs, m.driven.n_dofs],
       "factor_nnz": [m.driver.nnz_L, m.driven.nnz_L],
       "condensed": [int(m.driver.C.shape[0]), int(m.driven.C.shape[0])],
       "width_elements": m.quality.width_elements, "positions": []}
for t in th:
    row = {"theta_rad": float(t)}
    t1 = time.perf_counter()
    k_strain = plane_reference(m, t, "strain").k
    k_stress = plane_reference(m, t, "stress").k
    row["k2d_strain_N_m"], row["k2d_stress_N_m"] = k_strain, k_stress
    t2 = time.perf_counter()
    sm = slice_position(m2, float(t), T)
    row["slice_setup_s"] = time.perf_counter() - t2
    row["slice_structural_spread_rel"] = sm.timings.get("structural_spread_rel")
    row["slice_harmonics_s"] = sm.timings.get("slice_harmonics_s")
    for name, ld in LEADS.items():
        m.leads = ld
        t3 = time.perf_counter()
        s = m.solve(float(t))
        solve3d = time.perf_counter() - t3
        ss = sm.solve(40, ld[0], ld[1], ld[2])
        w = m.width_weights_m
        q = s.load_N_m.sum(axis=0)
        row[name] = {
            "k3d_N_m": s.k, "lte_m": s.lte, "nlte_m": s.nlte, "share": s.share.tolist(),
            "z_m": s.z_m.tolist(), "load3d_N_m": q.tolist(), "peak3d_N_m": s.peak_N_m,
            "centroid3d_m": s.centroid_m, "k_h_beta_3d": float(q.max() / (q @ w / w.sum())),
            "solve3d_s": solve3d,
            "k_slice_N_m": ss.k, "peak_slice_N_m": ss.peak_N_m, "centroid_slice_m": ss.centroid_m,
            "k_h_beta_slice": float(ss.load_N_m.sum(0).max() / ss.load_N_m.sum(0).mean()),
            "load_slice_N_m": ss.load_N_m.sum(axis=0).tolist(), "z_slice_m": ss.z_m.tolist(),
            "slice_solve_s": ss.solve_time_s,
            "slice_vs_3d_k_rel": (ss.k - s.k) / s.k,
            "slice_vs_3d_peak_ratio": ss.peak_N_m / s.peak_N_m,
            "slice_vs_3d_centroid_diff_m": ss.centroid_m - s.centroid_m,
            "ratio_3d_plane_strain": s.k / k_strain, "ratio_3d_plane_stress": s.k / k_stress,
        }
        # the same slices coupled by the Pasternak shear layer, the baseline of this run
        sp_ = sm.solve(40, ld[0], ld[1], ld[2], coupling="pasternak")
        row[name]["pasternak"] = {
            "k_slice_N_m": sp_.k, "peak_slice_N_m": sp_.peak_N_m,
            "centroid_slice_m": sp_.centroid_m, "load_slice_N_m": sp_.load_N_m.sum(axis=0).tolist(),
            "slice_vs_3d_k_rel": (sp_.k - s.k) / s.k,
            "slice_vs_3d_peak_ratio": sp_.peak_N_m / s.peak_N_m,
            "slice_vs_3d_centroid_diff_m": sp_.centroid_m - s.centroid_m,
            "slice_solve_s": sp_.solve_time_s}
        if name == "aligned":
            row[name]["uniformity_beyond_one_module"] = s.uniformity(pair.driver.module)
    m.leads = (None, None, None)
    out["positions"].append(row)
out["max_rss_GB"] = rss_gb()
print(json.dumps(out, default=float))
"""

_ONE = _PRELUDE + r"""
name = sys.argv[1]
levels = {
    "test": Quality3D("test", QUALITIES["coarse"].scaled(2.0), 4),
    "coarse": QUALITIES_3D["coarse"],
    "coarse_inplane_8": QUALITIES_3D["default"],
    "default_inplane_4": Quality3D("default_inplane_4", QUALITIES["default"], 4),
}
th = float(fe3d_positions(pair, 1)[0])
t0 = time.perf_counter()
m = build_fe3d_model(pair, case.material, T, [th], levels[name])
build = time.perf_counter() - t0
s = m.solve(th)
print(json.dumps({"level": name, "k_N_m": s.k, "build_s": build, "max_rss_GB": rss_gb(),
                  "n_dofs": [m.driver.n_dofs, m.driven.n_dofs],
                  "factor_nnz": [m.driver.nnz_L, m.driven.nnz_L],
                  "k2d_strain_N_m": plane_reference(m, th, "strain").k}, default=float))
"""

_FACTOR = _PRELUDE + r"""
import scipy.sparse as sp, scipy.sparse.linalg as spla
import gearstiff.fem.elasticity3d as e3
from gearstiff.fem.bodies import body_mesh_request
from gearstiff.fem.mesh import mesh_domain
from gearstiff.fem.twobody import contact_model_specs
th = float(fe3d_positions(pair, 1)[0])
d, _, _ = contact_model_specs(pair, case.material, T, np.array([th]), QUALITIES["coarse"])
mesh = mesh_domain(body_mesh_request(d.gear, d.drive_side, d.fine_teeth, d.sizes))
line = e3.LineMesh(np.array([0.0, 0.005, 0.01]))
captured = {}
class Capture:
    def __init__(self, K, perm, keep=True):
        captured["K"], captured["perm"] = K, perm
        self.nnz_L = 0
orig = e3._Factor
e3._Factor = Capture
body = e3.ExtrudedBody(mesh, line, case.material, ["bore"], mid_plane="symmetric")
e3._Factor = orig
K, perm = captured["K"], captured["perm"]
out = {"unknowns": int(K.shape[0])}
t0 = time.perf_counter(); f = orig(K, perm, keep_solver=False)
out["block_superlu_s"] = time.perf_counter() - t0; out["block_superlu_nnz_L"] = f.nnz_L
t0 = time.perf_counter()
lu = spla.splu(sp.csc_matrix(K), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
               options={"SymmetricMode": True})
out["superlu_mmd_s"] = time.perf_counter() - t0; out["superlu_mmd_nnz_L"] = int(lu.L.nnz)
del lu
from cholespy import CholeskySolverD, MatrixType
c = sp.coo_matrix(K)
t0 = time.perf_counter()
CholeskySolverD(K.shape[0], c.row.astype(np.int32), c.col.astype(np.int32), c.data,
                MatrixType.COO)
out["cholmod_s"] = time.perf_counter() - t0
from gearstiff.fem.api import fe_stiffness
t0 = time.perf_counter()
r = fe_stiffness(case, "sun_planet", positions=list(fe3d_positions(pair, 3)), quality="coarse",
                 study=False, use_cache=False)
out["fe2d_coarse_3_positions_s"] = time.perf_counter() - t0
out["max_rss_GB"] = rss_gb()
print(json.dumps(out, default=float))
"""


def _load() -> list[float]:
    return [round(v, 2) for v in os.getloadavg()]


def run(code: str, *args: str) -> dict:
    """``code`` in a fresh interpreter with a fresh cache folder; its JSON plus the run data."""
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, GEARSTIFF_CACHE=tmp, GEARSTIFF_FE_PROCESSES="1")
        load0 = _load()
        t0 = time.perf_counter()
        out = subprocess.run([PY, "-c", code, *args], env=env, capture_output=True, text=True,
                             check=False, cwd=tmp)
        wall = time.perf_counter() - t0
        load1 = _load()
    base = {"wall_time_s": wall, "load_average_start": load0, "load_average_end": load1}
    if out.returncode != 0:
        return {**base, "error": out.stderr.strip()[-3000:]}
    return {**base, **json.loads(out.stdout.strip().splitlines()[-1])}


def _commit() -> str:
    return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                          capture_output=True, text=True).stdout.strip()


def main() -> None:
    if sys.argv[1:] == ["--only", "default"]:
        rec = json.loads(RESULTS.read_text(encoding="utf-8"))
        for key in ("factorisation", "convergence"):
            rec[key].setdefault("commit", rec.get("commit"))
        rec["default"] = {"commit": _commit(), "load_average_at_start": _load(),
                          **run(_DEFAULT)}
        rec["commit"] = _commit()
        RESULTS.write_text(json.dumps(rec, indent=2, default=float) + "\n", encoding="utf-8")
        print(f"wrote {RESULTS} (default section)")
        return
    rec: dict = {"machine": {"python": platform.python_version(), "platform": platform.platform(),
                             "cpus": os.cpu_count(), "load_average_at_start": _load()},
                 "commit": _commit()}
    rec["factorisation"] = run(_FACTOR)
    print("factorisation", json.dumps(rec["factorisation"])[:400], flush=True)
    rec["default"] = run(_DEFAULT)
    print("default", json.dumps(rec["default"])[:400], flush=True)
    conv = {}
    for level in ("test", "coarse", "coarse_inplane_8", "default_inplane_4"):
        conv[level] = run(_ONE, level)
        print(level, json.dumps(conv[level])[:300], flush=True)
    k = {n: v.get("k_N_m") for n, v in conv.items()}
    if all(v is not None for v in k.values()):
        conv["change_width_halved_rel"] = abs(k["coarse_inplane_8"] - k["coarse"]) / k["coarse"]
        conv["change_inplane_halved_rel"] = abs(k["default_inplane_4"] - k["coarse"]) / k["coarse"]
        conv["change_all_halved_test_to_default_rel"] = (
            abs(k["coarse_inplane_8"] - k["test"]) / k["coarse_inplane_8"])
    rec["convergence"] = conv
    rec["machine"]["load_average_at_end"] = _load()
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(rec, indent=2, default=float) + "\n", encoding="utf-8")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
