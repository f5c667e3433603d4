"""Physics validation of every cable model against closed-form and reference solutions.

``mjcable validate --out DIR [--quick]`` calls :func:`run_validation`: the cases of
:mod:`mjcable.validation.cases` on the mass-spring model, the MuJoCo chain and (cases 1-4)
MuJoCo's 1-D flex rod, with both end treatments, swept over the resolutions; it writes
``DIR/validation.json`` (the records), ``DIR/validation.md`` (the table and one section and
figure per case) and the figures. The exit code is 0 when every judged record passes, 1
otherwise.

The references (:mod:`mjcable.validation.references`) are independent of the models: linear beam
theory, Euler-Bernoulli frequencies and ``scipy.integrate.solve_bvp`` on the planar elastica,
itself checked against the elastica's elliptic-integral closed forms in the tests.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mjcable.validation import cases as C
from mjcable.validation.references import cantilever_frequencies

__all__ = ["run_validation", "collect"]


_CASES = (
    (C.case_small_load, ("1-cantilever-small-load",)),
    (C.case_large_load, ("2-cantilever-large-load", "2-cantilever-large-load-shape")),
    (C.case_buckling, ("3-buckling",)),
    (C.case_frequencies, ("4-frequency-1", "4-frequency-2")),
)


def _guarded(fn, cases, model, n: int, end: str, law: str = "continuum") -> list[dict[str, Any]]:
    """The case's records; if the model raises (a solve that fails, a chain that does not
    settle), one failed record per case with the reason, so the report still gets written."""
    try:
        out = fn(model, n, end, law)
    except Exception as exc:  # any model failure is a failed check
        out = []
        for case in cases:
            tol = C.tolerance_for(case, end, law, n)
            r = C.record(case, model.name, n, math.inf, end=end, law=law, tolerance=tol)
            r.update(passed=False, failure=f"{type(exc).__name__}: {exc}")
            r["spacing"] = model.spacing(n, end)
            out.append(r)
    return out if isinstance(out, list) else [out]


def collect(
    quick: bool = False,
    progress: Callable[[str], None] | None = None,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Run every case; return (records, meta). ``quick``: resolutions 10, 20, 40, one task per
    setup, a shorter time history."""
    say = progress or (lambda _msg: None)
    resolutions = C.QUICK_RESOLUTIONS if quick else C.RESOLUTIONS
    models = {
        "mass-spring": C.MassSpringModel(),
        "mujoco": C.MujocoChainModel(),
        "mujoco-flex": C.FlexRodModel(),
    }
    records: list[dict[str, Any]] = []
    timing: dict[str, float] = {}
    t_all = time.perf_counter()

    for name, model in models.items():
        t0 = time.perf_counter()
        for end in ("paper", "corrected"):
            for n in resolutions:
                say(f"{name}, {end} ends, n = {n}")
                for fn, cases in _CASES:
                    records.extend(_guarded(fn, cases, model, n, end))
        timing[f"cases 1-4, {name}"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    records.extend(_mujoco_extras(models["mujoco"], resolutions, quick, say))
    timing["case 4, MuJoCo extras"] = time.perf_counter() - t0

    say("convergence orders")
    records.extend(C.convergence_records(records))

    say("bending laws")
    t0 = time.perf_counter()
    records.extend(C.bending_law_records({k: models[k] for k in ("mass-spring", "mujoco")}))
    timing["case 7"] = time.perf_counter() - t0

    tasks = C.shipped_tasks(limit=3 if quick else None)
    say(f"stretch on {len(tasks)} tasks")
    t0 = time.perf_counter()
    records.extend(C.stretch_records(tasks))
    timing["case 5"] = time.perf_counter() - t0

    say(f"cross-model statics on {len(tasks)} tasks")
    t0 = time.perf_counter()
    records.extend(C.cross_model_records(tasks, variants=("paper", "corrected")))
    timing["case 8"] = time.perf_counter() - t0

    timing["total"] = time.perf_counter() - t_all
    return records, _meta(quick, resolutions, tasks, timing, records)


def _mujoco_extras(mj, resolutions, quick: bool, say) -> list[dict[str, Any]]:
    """The plants' default armature (reported), and the first two frequencies measured from a
    simulated time history at the checked resolution (judged like case 4)."""
    records: list[dict[str, Any]] = []
    plant_like = C.MujocoChainModel(armature=None)
    for end in ("paper", "corrected"):
        for n in resolutions:
            for r in C.case_frequencies(plant_like, n, end, "continuum", tolerance=None):
                r["method"] = "eigenproblem, the plants' default joint armature"
                r["variant"] = "plant armature"
                records.append(r)
    for end in ("paper", "corrected"):
        say(f"mujoco, simulated frequencies, {end} ends")
        w, info = mj.simulated_frequencies(C.CHECK_N, end, "continuum", periods=6 if quick else 10)
        cab = mj.cable
        w_ref = cantilever_frequencies(cab.bending_rigidity, cab.linear_density, cab.length)
        for k in range(2):
            case = f"4-frequency-{k + 1}"
            tol = C.tolerance_for(case, end, "continuum", C.CHECK_N) if k == 0 else None
            records.append(
                C.record(
                    case,
                    "mujoco",
                    C.CHECK_N,
                    w[k] / w_ref[k] - 1.0,
                    end=end,
                    law="continuum",
                    tolerance=tol,
                    unit="relative",
                    quantity=f"omega_{k + 1} / omega_{k + 1},EB - 1",
                    spacing=mj.spacing(C.CHECK_N, end),
                    omega=float(w[k]),
                    omega_reference=float(w_ref[k]),
                    method="simulated tip history (damping off), fitted",
                    sweep=False,
                    **info,
                )
            )
    return records


def _meta(quick, resolutions, tasks, timing, records) -> dict[str, Any]:
    return {
        "quick": quick,
        "resolutions": list(resolutions),
        "tasks": [t.name for t in tasks],
        "cable": {
            "length": C.VALIDATION_CABLE.length,
            "diameter": C.VALIDATION_CABLE.diameter,
            "youngs_modulus": C.VALIDATION_CABLE.youngs_modulus,
            "linear_density": C.VALIDATION_CABLE.linear_density,
            "bending_rigidity": C.VALIDATION_CABLE.bending_rigidity,
        },
        "loads": {"small": C.SMALL_LOAD, "large": C.LARGE_LOAD, "compression": C.COMPRESSION},
        "timing_s": timing,
        "law_verdict": C.law_verdict(records),
    }


def run_validation(out_dir: Path, quick: bool = False) -> int:
    """Run the validation, write the report into ``out_dir``; 0 if every judged record passed."""
    from mjcable.validation.report import write_report

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    def progress(msg: str) -> None:
        sys.stderr.write(f"validate: {msg}\n")

    records, meta = collect(quick=quick, progress=progress)
    paths = write_report(out_dir, records, meta)
    judged = [r for r in records if r["passed"] is not None]
    failed = [r for r in judged if not r["passed"]]
    print(
        f"validate: {len(judged) - len(failed)}/{len(judged)} checks passed, "
        f"{len(records) - len(judged)} records reported only, "
        f"{meta['timing_s']['total']:.1f} s; wrote {', '.join(str(p) for p in paths)}"
    )
    for r in failed:
        where = r.get("task") or r.get("end_treatment")
        print(
            f"  FAILED {r['case']} {r['model']} n={r['n']} ({where}): "
            f"{r['error']:.4g} vs {r['tolerance']:.4g}"
        )
    return 0 if not failed else 1
