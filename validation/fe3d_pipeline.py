"""The pipeline's steps across the face width: which run, and where their records go.

Planned here, computed by :mod:`gearstiff.validation.fe3d_steps` (kept apart so that the
steps' cache keys hold the step code and not the planning code):

- ``face_load/PAIR`` for every gear pair of the case (the validated ones and those of their
  geometric twins whose misalignment or rated torque differ), in every run: the slice model's
  2D FE at coarse in-plane sizes, a few seconds per pair; a twin with the same misalignment and
  torque (``Plan.face_load_twins``) gets its twin's record, marked ``twin_of``;
- ``fe3d/PAIR`` for every validated gear pair and ``fe3d_fields/PAIR`` for one of them (the
  sun-planet pair of a gearbox, else the first gear pair), with ``Settings.fe3d`` only (the
  full settings: ``gearstiff run --fe3d``), run by the FE worker processes.

``results.json`` holds them under ``fe3d``: ``enabled``, ``reason`` (why the 3D steps did not
run), ``quality``, ``accuracy_grade``, ``face_load.PAIR``, ``fe3d.PAIR`` and ``fields`` (step
records).
"""

from __future__ import annotations

from typing import Any

from gearstiff.validation.plan import PlannedStep

__all__ = ["face_load_steps", "fe3d_planned_steps", "fe3d_step_count", "not_run_reason",
           "record_fe3d", "start_fe3d"]


def _gear_pairs(plan: Any) -> list[str]:
    return [p for p in plan.pairs if p not in plan.splines]


def not_run_reason(settings: Any) -> str | None:
    """Why the 3D FE steps do not run with ``settings`` (None: they run)."""
    if settings.quick:
        return ("the 3D FE steps run with the full settings only (gearstiff run --fe3d, "
                "without --quick)")
    if not settings.fe3d:
        return ("the 3D FE steps were not requested: gearstiff run --fe3d (Settings.fe3d) "
                "adds them")
    return None


def _fields_pair(plan: Any) -> str | None:
    gears = _gear_pairs(plan)
    for name in gears:
        if plan.pairs[name] == "sun-planet":
            return name
    return gears[0] if gears else None


def face_load_steps(plan: Any) -> list[PlannedStep]:
    """``face_load/PAIR`` of every gear pair of the case (validated pairs and their twins)."""
    from gearstiff.validation.fe3d_steps import ACCURACY_GRADE, FE3D_QUALITY, N_SLICES

    names = [*_gear_pairs(plan), *(t for t in plan.twins if t not in plan.face_load_twins)]
    return [PlannedStep(f"face_load/{n}", "face_load", n,
                        {"torque_Nm": plan.rated_Nm.get(n), "quality": FE3D_QUALITY,
                         "n_slices": N_SLICES, "grade": ACCURACY_GRADE}) for n in names]


def fe3d_planned_steps(plan: Any) -> list[PlannedStep]:
    """``fe3d/PAIR`` of every validated gear pair and ``fe3d_fields/PAIR`` of one, when the
    settings ask for them (:func:`not_run_reason`)."""
    from gearstiff.validation.fe3d_steps import ACCURACY_GRADE, FE3D_QUALITY

    if not_run_reason(plan.settings) is not None:
        return []
    steps = [PlannedStep(f"fe3d/{n}", "fe3d", n, {"torque_Nm": plan.rated_Nm.get(n),
                                                  "quality": FE3D_QUALITY,
                                                  "grade": ACCURACY_GRADE})
             for n in _gear_pairs(plan)]
    if (f := _fields_pair(plan)) is not None:
        steps.append(PlannedStep(f"fe3d_fields/{f}", "fe3d_fields", f,
                                 {"torque_Nm": plan.rated_Nm.get(f), "quality": FE3D_QUALITY}))
    return steps


def fe3d_step_count(plan: Any) -> int:
    """Steps this module adds to a run of ``plan``."""
    return len(face_load_steps(plan)) + len(fe3d_planned_steps(plan))


def start_fe3d(results: dict, plan: Any) -> None:
    """The ``fe3d`` entry of ``results`` before its steps: every planned record pending."""
    from gearstiff.validation.fe3d_steps import ACCURACY_GRADE, FE3D_QUALITY

    pending = {"status": "pending", "reason": "not computed (yet)"}
    reason = not_run_reason(plan.settings)
    sec: dict[str, Any] = {"enabled": reason is None, "reason": reason,
                           "quality": FE3D_QUALITY, "accuracy_grade": ACCURACY_GRADE,
                           "face_load": {s.pair: dict(pending) for s in face_load_steps(plan)},
                           "face_load_twins": dict(plan.face_load_twins),
                           "fe3d": {}, "fields": None}
    for twin in plan.face_load_twins:
        sec["face_load"][twin] = dict(pending)
    for s in fe3d_planned_steps(plan):
        if s.kind == "fe3d":
            sec["fe3d"][s.pair] = dict(pending)
        else:
            sec["fields"] = dict(pending)
    if reason is not None:
        sec["fields"] = {"status": "not_run", "reason": reason}
    results["fe3d"] = sec


def record_fe3d(results: dict, step: PlannedStep, rec: dict) -> None:
    """Put the record of a ``face_load``, ``fe3d`` or ``fe3d_fields`` step in place."""
    sec = results["fe3d"]
    if step.kind == "face_load":
        sec["face_load"][step.pair] = rec
        for twin, of in (sec.get("face_load_twins") or {}).items():
            if of == step.pair:  # same gears, leads, misalignment and torque
                data = rec.get("data")
                sec["face_load"][twin] = {**rec, "twin_of": of,
                                          "data": {**data, "pair": twin} if data else data}
    elif step.kind == "fe3d":
        sec["fe3d"][step.pair] = rec
    else:
        sec["fields"] = rec
