"""Step-time benchmark of the mass-spring cable (:mod:`mjcable.cables.mass_spring`).

:func:`step_times` times one simulation step per cable size and solver on a plant-like motion: a
Table 1 cable (L = 0.7 m, d = 3 mm so that it fits N = 200, Y = 100 MPa, k_d = 25 N s/m,
0.02 kg/m), initially straight, end 1 held fixed and end 2 swung sideways while turning, at up
to 0.03 m/s and 0.08 rad/s (the paper's eta), h = 0.01 s. Each record is the mean wall time per
step over ``steps`` steps, the best of ``repeats`` runs (the least disturbed by other processes),
for :meth:`MassSpringCable.step` and for the plant's ``move(target, h)`` (one step plus the
plant's per-call overhead: pose interpolation and the health check).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from mjcable.cables.mass_spring import SOLVERS, MassSpringCable, SolveFailure
from mjcable.core.task import Cable
from mjcable.errors import PlantFailure

DEFAULT_NS = (10, 20, 50, 100, 200)


def _cable(n: int) -> Cable:
    return Cable(
        length=0.7,
        points=n,
        diameter=0.003,
        youngs_modulus=100e6,
        damping=25.0,
        linear_density=0.02,
    )


def _pose_path(model: MassSpringCable, steps: int) -> np.ndarray:
    """End 2 swings sideways (0.02 m) and turns (0.05 rad) with a 4 s period: peak speeds
    0.031 m/s and 0.079 rad/s, the paper's eta."""
    p0 = model.poses
    s = np.sin(2.0 * np.pi * model.h * np.arange(1, steps + 1) / 4.0)
    path = np.repeat(p0[None], steps, axis=0)
    path[:, 1, 1] += 0.02 * s
    path[:, 1, 2] += 0.05 * s
    return path


def _time_model(n: int, solver: str, steps: int, repeats: int) -> dict[str, Any]:
    best = float("inf")
    model = None
    for _ in range(repeats):
        model = MassSpringCable.from_cable(_cable(n), solver=solver)
        path = _pose_path(model, steps)
        model.step(path[0])  # warm-up (first-call costs)
        t0 = time.perf_counter()
        for k in range(1, steps):
            model.step(path[k])
        best = min(best, (time.perf_counter() - t0) / (steps - 1))
    out: dict[str, Any] = {"step_ms": best * 1e3}
    if solver == "cg" and model is not None:
        out["cg_iterations_mean"] = model.cg_iterations / max(1, model.cg_solves)
    return out


def _time_plant(n: int, solver: str, steps: int, repeats: int) -> float:
    from mjcable.core.task import Task
    from mjcable.plants.mass_spring import MassSpringPlant

    cable = _cable(n)
    shape = np.zeros((n, 2))
    shape[:, 0] = np.linspace(0.0, cable.length, n)
    task = Task(
        name="bench", setup="BMDeform", description="", cable=cable, initial=shape, desired=shape
    )
    best = float("inf")
    for _ in range(repeats):
        plant = MassSpringPlant(task, solver=solver)
        path = _pose_path(plant.model, steps)
        plant.move(path[0], plant.h)
        t0 = time.perf_counter()
        for k in range(1, steps):
            plant.move(path[k], plant.h)
        best = min(best, (time.perf_counter() - t0) / (steps - 1))
    return best * 1e3


def step_times(
    ns: tuple[int, ...] = DEFAULT_NS,
    solver: str | tuple[str, ...] = SOLVERS,
    *,
    steps: int = 300,
    repeats: int = 3,
) -> list[dict[str, Any]]:
    """One record per (N, solver): ``{"n", "solver", "step_ms", "move_ms", "steps", "repeats"}``
    (+ ``"cg_iterations_mean"`` for CG). A solve that fails gives ``"error"`` instead of times."""
    solvers = (solver,) if isinstance(solver, str) else tuple(solver)
    for s in solvers:
        if s not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}, got {s!r}")
    records: list[dict[str, Any]] = []
    for n in ns:
        for s in solvers:
            rec: dict[str, Any] = {"n": int(n), "solver": s, "steps": steps, "repeats": repeats}
            try:
                rec.update(_time_model(n, s, steps, repeats))
                rec["move_ms"] = _time_plant(n, s, steps, repeats)
            except (SolveFailure, PlantFailure) as exc:
                rec["error"] = str(exc)
            records.append(rec)
    return records


def format_table(records: list[dict[str, Any]]) -> str:
    lines = [f"{'N':>5} {'solver':>7} {'step ms':>9} {'move ms':>9} {'CG it.':>7}"]
    for r in records:
        if "error" in r:
            lines.append(f"{r['n']:>5} {r['solver']:>7}  failed: {r['error']}")
            continue
        it = f"{r['cg_iterations_mean']:7.1f}" if "cg_iterations_mean" in r else f"{'':>7}"
        lines.append(f"{r['n']:>5} {r['solver']:>7} {r['step_ms']:9.4f} {r['move_ms']:9.4f} {it}")
    return "\n".join(lines)


def main() -> int:
    print(format_table(step_times()))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
