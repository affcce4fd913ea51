"""The pipeline's derived numbers (closed forms), what each step reads of the case, and restart
after interruption."""

from __future__ import annotations

import csv
import json
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import pytest

from gearstiff.geometry.case import default_case_path, parse_case
from gearstiff.validation import compare as C
from gearstiff.validation import pipeline as P
from gearstiff.validation import plan as PL
from gearstiff.validation.cli import main
from gearstiff.validation.common import finite_json
from gearstiff.validation.dynamics_records import dynamics_series
from gearstiff.validation.outputs import SCHEMA, write_csv
from gearstiff.validation.steps import StepStore

PAIR_CASE = """
[case]
name = "input_pair_only"
kind = "pair"
material = "steel"

[material.steel]
youngs_modulus_Pa = 206e9
poisson_ratio = 0.3
density_kg_m3 = 7850

[tooth_system]
pressure_angle_deg = 25.0
module_mm = 3.0
rack_tip_radius_coefficient = 0.30

[gears]
pinion = { teeth = 18, face_width_mm = 15, bore_diameter_mm = 30 }
wheel = { teeth = 100, face_width_mm = 15, bore_diameter_mm = 200 }

[pairs]
p_w = { driver = "pinion", driven = "wheel", center_distance_mm = 177.0 }
"""


def test_single_zone_mean_of_a_rectangular_tvms() -> None:
    # contact ratio 1.4: double contact over the first 0.4 of the period (k2), single over the
    # rest (k1); cell-centred samples over three periods starting one period back, so no sample
    # sits on a zone boundary: the reduction modulo the period must put each in its zone.
    period, eps, k1, k2 = 0.2, 1.4, 2.3e8, 4.1e8
    n = 50
    theta = [((i + 0.5) / n - 1.0) * period for i in range(3 * n)]
    k = [k2 if (i % n) < (eps - 1) * n else k1 for i in range(3 * n)]
    zones = [((eps - 1) * period, period)]
    assert C.single_zone_mean(theta, k, period, zones) == pytest.approx(k1, rel=1e-15)
    double = C.single_zone_mean(theta, k, period, [(0.0, (eps - 1) * period)])
    assert double == pytest.approx(k2, rel=1e-15)
    assert C.single_zone_mean([0.05], [1.0], period, [(0.1, 0.15)]) is None
    with pytest.raises(ValueError, match="mesh_period_rad"):
        C.single_zone_mean(theta, k, 0.0, zones)
    with pytest.raises(ValueError, match="len"):
        C.single_zone_mean(theta, k[:-1], period, zones)


def test_relative_difference_uses_the_papers_convention() -> None:
    # The reference paper: single-tooth mean 3.05e8 N/m by FE, 3.18e8 N/m by PEM, "relative error
    # 4.3 %".
    rd = C.relative_difference(3.05e8, 3.18e8)
    assert rd == pytest.approx(-0.13 / 3.05)
    assert round(abs(rd) * 100, 1) == 4.3
    assert C.relative_difference(None, 1.0) is None
    assert C.relative_difference(0.0, 1.0) is None


def test_peak_to_peak_table() -> None:
    fe = {"peak_to_peak": {"g11": {"x_m": 2e-6, "torsional_um": 3.0}, "s": {"x_m": 1e-6}}}
    pem = {"peak_to_peak": {"g11": {"x_m": 1e-6, "torsional_um": 4.0}}}
    t = C.peak_to_peak_table(fe, pem)
    assert t["g11"]["x_m"] == {"fe": 2e-6, "pem": 1e-6, "rel_diff": pytest.approx(1.0)}
    assert t["g11"]["torsional_um"]["rel_diff"] == pytest.approx(-0.25)
    assert t["s"]["x_m"] == {"fe": 1e-6}
    assert C.peak_to_peak_table(None, None) == {}


def test_load_torques_scale_with_the_output_torque() -> None:
    case = SimpleNamespace(studies=SimpleNamespace(load_torque_Nm=(7000.0, 5000.0, 8000.0,
                                                                    6000.0)))
    gb = SimpleNamespace(torques_Nm={"carrier": 10000.0})
    assert PL.load_torques(case, gb, 250.0, None) == pytest.approx([125.0, 150.0, 175.0, 200.0])
    assert PL.load_torques(case, gb, 250.0, 2) == pytest.approx([125.0, 200.0])
    assert PL.load_torques(case, gb, 250.0, 1) == pytest.approx([125.0])
    assert PL.load_torques(case, gb, 250.0, 0) == []
    assert PL.load_torques(SimpleNamespace(studies=None), gb, 250.0, None) == []


def test_csv_round_trip(tmp_path: Path) -> None:
    # every per-position array of a curve record is (positions, tooth pairs)
    rec = {"theta_rad": [0.0, 0.1, 0.2], "k_N_m": [3.1e8, 1 / 3, 2.9e8],
           "load_share": [[0.6, 0.4], [1.0, 0.0], [0.55, 0.45]], "mean_N_m": 3.0e8,
           "peak_pressure_Pa": [[1e9, 2e9], [1.5e9], [1.1e9, 2.1e9]]}
    path = tmp_path / "r.csv"
    assert write_csv(path, rec)
    rows = list(csv.DictReader(path.open()))
    assert [float(r["k_N_m"]) for r in rows] == rec["k_N_m"]  # repr: exact
    assert [float(r["load_share_1"]) for r in rows] == [0.4, 0.0, 0.45]
    assert rows[1]["peak_pressure_Pa_1"] == ""
    assert float(rows[2]["peak_pressure_Pa_1"]) == 2.1e9
    assert not write_csv(tmp_path / "none.csv", {"mean_N_m": 1.0})


def test_cache_keys_follow_what_each_step_reads() -> None:
    text = default_case_path().read_text(encoding="utf-8")
    base = parse_case(text)
    exc = parse_case(text.replace("eccentricity_um = 10 ", "eccentricity_um = 12 "))
    wide = parse_case(text.replace(
        "pinion_g11     = { teeth = 18,  profile_shift = 0.0, face_width_mm = 15",
        "pinion_g11     = { teeth = 18,  profile_shift = 0.0, face_width_mm = 16"))
    assert exc.hash != base.hash and wide.hash != base.hash
    for kind in ("pem", "iso", "fe", "fe_fields"):
        assert PL.case_key(exc, kind, "g11_g2") == PL.case_key(base, kind, "g11_g2")
        assert PL.case_key(wide, kind, "g11_g2") != PL.case_key(base, kind, "g11_g2")
        assert PL.case_key(wide, kind, "sun_planet") == PL.case_key(base, kind, "sun_planet")
    assert PL.case_key(exc, "dynamics", None) != PL.case_key(base, "dynamics", None)
    assert PL.case_key(base, "fit", "g11_g2") == ""


def new_run(tmp_path: Path, toml: str = PAIR_CASE) -> P._Run:
    case = parse_case(toml)
    return P._Run(out=tmp_path, store=StepStore(tmp_path / "cache"), case_toml=toml, case=case,
                  plan=PL.make_plan(case, PL.Settings(pair_torque_Nm=100.0)),
                  results={"steps": {}, "schema": SCHEMA})


def test_a_failing_or_missing_step_is_recorded_and_the_run_goes_on(tmp_path: Path) -> None:
    run = new_run(tmp_path)
    bad = run.step(PL.PlannedStep("bogus", "bogus"))
    assert bad["status"] == "failed" and "bogus" in bad["reason"]
    gone = run.step(PL.PlannedStep("nope", "geometry"), missing="no such piece")
    assert gone == {**gone, "status": "not_available", "reason": "no such piece"}
    ok = run.step(PL.PlannedStep("geometry", "geometry", options={"pairs": ["p_w"]}))
    assert ok["status"] == "done"
    assert ok["data"]["pairs"]["p_w"]["contact_ratio"] > 1.0
    assert ok["files"] == {"mesh-p_w": "files/geometry/mesh-p_w.png"}
    saved = json.loads((tmp_path / "results.json").read_text())
    assert [saved["steps"][s]["status"] for s in ("bogus", "nope", "geometry")] == [
        "failed", "not_available", "done"]
    assert json.loads((tmp_path / "steps" / "bogus.json").read_text())["status"] == "failed"


def test_interrupted_run_restarts_from_its_finished_steps(tmp_path: Path, monkeypatch,
                                                          capsys) -> None:
    monkeypatch.delenv("GEARSTIFF_CACHE", raising=False)
    case_file = tmp_path / "pair.toml"
    case_file.write_text(PAIR_CASE, encoding="utf-8")
    out = tmp_path / "out"
    settings = replace(PL.Settings.quick_settings(), pair_torque_Nm=262.6, jobs=1)
    with pytest.raises(KeyboardInterrupt):
        P.run_pipeline(case_file, out, settings=settings, progress=False, stop_after=3)
    first = json.loads((out / "results.json").read_text())
    assert first["provenance"]["interrupted"] is True
    finished = list(first["steps"])
    assert finished == ["geometry", "pem/p_w", "iso/p_w"]
    assert all(first["steps"][s]["status"] == "done" for s in finished)
    saved = {s: json.loads((out / first["steps"][s]["json"]).read_text()) for s in finished}
    assert (out / "csv" / "pem__p_w.csv").is_file()  # written as soon as the step finished

    code = main(["run", str(case_file), "--quick", "--torque", "262.6", "--out", str(out),
                 "--no-progress"])
    second = json.loads((out / "results.json").read_text())
    assert code == 0, P.failed_steps(second)
    assert all(r["status"] == "done" for r in second["steps"].values()), second["steps"]
    assert second["provenance"]["interrupted"] is False
    for s in finished:
        assert second["steps"][s]["cached"] is True, s
        again = json.loads((out / second["steps"][s]["json"]).read_text())
        assert again["data"] == saved[s]["data"]
    assert set(second["steps"]) >= {"fe/p_w", "fe_fields/p_w", "fit/pem/p_w", "fit/fe/p_w",
                                    "report"}
    assert (out / "report.html").is_file()
    fe = second["pairs"]["p_w"]["fe"]["data"]
    assert fe["torque_Nm"] == 262.6 and fe["method"] == "fe"
    assert list((out / "vtu" / "fe_fields__p_w").glob("*.vtu"))  # FE fields, for ParaView
    # the curve is (positions, tooth pairs), in the CSV as in the record
    rows = list(csv.DictReader((out / "csv" / "fe__p_w.csv").open()))
    assert len(rows) == fe["positions"] == len(fe["load_share"])
    assert {f"load_share_{j}" for j in range(len(fe["tooth_pairs"]))} <= set(rows[0])
    # the reference paper-style comparison is filled in from the two records
    s = second["pairs"]["p_w"]["summary"]
    assert s["rel_diff_fe_pem"]["mean"] == pytest.approx(
        (fe["mean_N_m"] - s["pem"]["mean_N_m"]) / fe["mean_N_m"], rel=1e-12)
    assert "report:" in capsys.readouterr().out


def test_dynamics_series_spectra_are_exact() -> None:
    # a record of 20 periods of 100 Hz, sampled 64 times a period: x = 3 um cos(2 pi 200 t),
    # u = 2 um + 5 um sin(2 pi 100 t); the spectra come from the whole record
    import numpy as np

    n = 20 * 64
    t = 0.3 + np.arange(n) / (100.0 * 64)
    x = 3e-6 * np.cos(2 * np.pi * 200 * (t - 0.3))
    u = 2e-6 + 5e-6 * np.sin(2 * np.pi * 100 * (t - 0.3))
    out = dynamics_series(t, np.column_stack([x, u]), [("s", "x"), ("s", "u")],
                          {"sun_planet": 100.0}, window_periods=2.0, harmonics_shown=3.0,
                          max_samples=50)
    f = np.array(out["spectrum"]["f_hz"])
    assert f[1] == pytest.approx(5.0) and f[-1] <= 300.0  # 1 / 0.2 s; kept up to 3 f_m
    amp_x = np.array(out["spectrum"]["components"]["s"]["x_m"])
    amp_u = np.array(out["spectrum"]["components"]["s"]["torsional_um"])
    assert amp_x[np.argmin(abs(f - 200.0))] == pytest.approx(3e-6, rel=1e-9)
    assert amp_u[np.argmin(abs(f - 100.0))] == pytest.approx(5.0, rel=1e-9)  # um
    assert amp_u[0] == pytest.approx(0.0, abs=1e-9)  # mean removed
    hist = out["time_history"]
    assert len(hist["t_s"]) <= 50
    assert hist["window_s"] == pytest.approx(0.02, rel=0.02)  # two periods of 100 Hz
    assert max(hist["components"]["s"]["torsional_um"]) == pytest.approx(7.0, rel=1e-2)


def test_geometry_twins_and_non_finite_values() -> None:
    case = parse_case(default_case_path().read_text(encoding="utf-8"))
    assert PL.geometry_twins(case, ["g11_g2", "sun_planet"]) == {"g12_g2": "g11_g2"}
    assert PL.geometry_twins(case, ["sun_planet"]) == {}
    data, bad = finite_json({"a": [1.0, float("nan")], "b": {"c": float("inf"), "d": 2}})
    assert data == {"a": [1.0, None], "b": {"c": None, "d": 2}}
    assert bad == ["/a/1", "/b/c"]


def test_validated_pairs_and_bad_settings(tmp_path: Path, capsys) -> None:
    case = parse_case(default_case_path().read_text(encoding="utf-8"))
    roles = PL.validated_pairs(case)
    assert list(roles) == ["g11_g2", "sun_planet", "planet_ring", "hg_h1", "h2_hs"]
    assert set(parse_case(PAIR_CASE).pairs) == set(PL.validated_pairs(parse_case(PAIR_CASE)))
    with pytest.raises(ValueError, match="fe_positions = 4 is below the minimum 8"):
        PL.Settings(fe_positions=4)
    with pytest.raises(ValueError, match="jobs = 0"):
        PL.Settings(jobs=0)
    with pytest.raises(ValueError, match="pair_torque_Nm = -1"):
        PL.Settings(pair_torque_Nm=-1.0)
    # a torque for a gearbox case is refused before anything runs: exit 2, one line
    assert main(["run", "--torque", "100", "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "applies to a case of kind 'pair'" in err and len(err.strip().splitlines()) == 1
    assert main(["run", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")]) == 2


def test_spline_summary_compares_tooth_pair_and_torsional_stiffness() -> None:
    entry = {"geometry": {}, "face_width_m": 0.03,
             "fe": {"status": "done", "data": {"mean_N_m": 1.0e10,
                                               "tooth_pair_stiffness_N_m": 3.3e8,
                                               "torsional_stiffness_Nm_rad": 6.6e6}},
             "pem": {"status": "done", "data": {"mean_N_m": 2.0e10,
                                                "tooth_pair_stiffness_N_m": 6.6e8,
                                                "torsional_stiffness_Nm_rad": 1.32e7}},
             "iso": {"status": "not_available", "reason": "splines"}}
    s = C.pair_summary(entry)
    assert s["rel_diff_fe_pem"] == {"mean": pytest.approx(-1.0),
                                    "tooth_pair": pytest.approx(-1.0),
                                    "torsional": pytest.approx(-1.0)}
    assert s["iso"] == {"status": "not_available", "reason": "splines"}


def test_a_twin_with_its_twins_misalignment_and_torque_shares_its_face_load_record() -> None:
    """g12_g2 has g11_g2's gears, leads, misalignment and rated torque: no face_load step of
    its own, its twin's record relabelled; a misalignment of its own gives it its own step."""
    from gearstiff.geometry.case import override_case
    from gearstiff.validation.fe3d_pipeline import face_load_steps, record_fe3d, start_fe3d

    text = default_case_path().read_text(encoding="utf-8")
    plan = PL.make_plan(parse_case(text), PL.Settings(quick=True))
    assert plan.face_load_twins == {"g12_g2": "g11_g2"}
    ids = [s.id for s in face_load_steps(plan)]
    assert "face_load/g11_g2" in ids and "face_load/g12_g2" not in ids
    res: dict = {}
    start_fe3d(res, plan)
    assert res["fe3d"]["face_load"]["g12_g2"]["status"] == "pending"
    step = next(s for s in face_load_steps(plan) if s.pair == "g11_g2")
    record_fe3d(res, step, {"status": "done", "data": {"pair": "g11_g2", "case": {"k": 1.0}}})
    twin = res["fe3d"]["face_load"]["g12_g2"]
    assert twin["twin_of"] == "g11_g2" and twin["data"] == {"pair": "g12_g2", "case": {"k": 1.0}}
    assert res["fe3d"]["face_load"]["g11_g2"]["data"]["pair"] == "g11_g2"
    own = override_case(text, {"pairs.g12_g2.misalignment.slope_um_per_mm": 0.5})
    plan2 = PL.make_plan(own, PL.Settings(quick=True))
    assert plan2.face_load_twins == {}
    assert "face_load/g12_g2" in [s.id for s in face_load_steps(plan2)]
