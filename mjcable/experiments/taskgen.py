"""Makes the shipped task files: the paper's 18 test cases (Fig. 5 and Fig. 9), as equilibria.

Each test case is given by grasp poses: the initial shape is the cable's equilibrium at the
initial poses (reached by continuation from a straight cable, so it is at rest), and the desired
shape is the equilibrium reached by moving the poses linearly from the initial to the goal poses
(continuation along that path, so the desired shape is on a branch the cable can actually take).
Both come from :class:`mjcable.cables.shape_model.ElasticaModel`, the limit of the mass-spring model
with rigid stretch springs; shapes depend on no stiffness magnitude.

UIDeform and BIDeform share their six cases (Fig. 5, L = 0.70 m): TC1, TC3, TC5 keep end 1's
angle, so one arm can reach them; TC2, TC4, TC6 rotate end 1, which UIDeform cannot do, so their
UIDeform files say `expect_unreachable = true` (the paper's UIDeform fails exactly there).
BMDeform has six cases of its own (Fig. 9, L = 0.50 m), far from the initial shape.

The tasks must test the planner, not the difference between the cable models: every desired
shape (an equilibrium of the 10-point model) must also be one the 20-capsule MuJoCo chain can
take to within MAX_MODEL_GAP_MM (mean error, poses optimised on the chain's statics,
:func:`mjcable.cables.statics.chain_statics`). The two discretisations disagree by about 2 mm
per radian of the sharpest joint bend, so the BIDeform poses keep every bend below about 0.35 rad
(BMDeform, with its shorter segments, up to 0.43 rad; the first version of these cases bent up to
0.72 rad and left gaps of 0.9-1.7 mm, which no planner could close on the chain).

Run `mjcable make-tasks` to rewrite the files (the package's, ``mjcable/data/tasks``, linked
from the repository's ``tasks/``); they are deterministic.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from mjcable import resources
from mjcable.cables.shape_model import ElasticaModel
from mjcable.cables.statics import chain_statics
from mjcable.core.geometry import resample_by_arclength, segment_angles, unit
from mjcable.core.task import Cable, Task, task_from_dict, task_to_toml
from mjcable.experiments.oracle import best_error

#: Desired shapes must be well inside their branch: near a fold (a snap-through) the softest
#: mode of the cable goes to zero, mm of pose error become cm of shape error and a dynamic cable
#: rings for seconds (seen with a softest mode of 0.05 on three early cases). Unit-free: the
#: smallest eigenvalue of the energy Hessian in the free angles with unit joint stiffness.
MIN_SOFTEST_MODE = 0.15

#: Largest mean error (mm) at which the 20-capsule chain can hold a desired shape (see above).
MAX_MODEL_GAP_MM = 0.7
CHAIN_SEGMENTS = 20

CABLE_70 = Cable(0.70, 10, 0.004, 100e6, 25.0, 0.02)
CABLE_50 = Cable(0.50, 10, 0.004, 100e6, 25.0, 0.02)


@dataclass(frozen=True)
class Case:
    tc: int
    description: str
    initial: tuple[tuple[float, float, float], tuple[float, float, float]]
    goal: tuple[tuple[float, float, float], tuple[float, float, float]]


# Poses (x, y, phi): end 1 then end 2. Fig. 5: end 1 is held at the origin.
FIG5 = [
    Case(
        1,
        "initial and desired shapes slightly different: an easy task",
        ((0, 0, 0.10), (0.68, 0.03, -0.10)),
        ((0, 0, 0.10), (0.67, 0.07, 0.05)),
    ),
    Case(
        2,
        "initial shape with a large negative slope, desired shape with a positive slope",
        ((0, 0, -0.50), (0.62, -0.28, -0.35)),
        ((0, 0, 0.50), (0.62, 0.28, 0.35)),
    ),
    Case(
        3,
        "flat initial shape; desired rises to about the middle, then runs horizontal",
        # Flat to the eye (a 3.5 mm arc): a straight, taut cable is a bifurcation, and which
        # way it buckles when first pushed is left to imperfections that differ between the
        # models (the MuJoCo chain went down where the 10-point model went up, and no planner
        # recovered). The arc decides the side; both ends keep phi1 = 0.02.
        ((0, 0, 0.02), (0.69995, 0.0, -0.02)),
        ((0, 0, 0.02), (0.66, 0.15, 0.0)),
    ),
    Case(
        4,
        "second half (near g2) concave down initially, concave up in the desired shape",
        ((0, 0, 0.12), (0.675, 0.02, -0.22)),
        ((0, 0, -0.10), (0.68, 0.02, 0.20)),
    ),
    Case(
        5,
        "a gentle smooth curve, a small deviation from the initial shape",
        ((0, 0, 0.10), (0.675, 0.03, -0.08)),
        ((0, 0, 0.10), (0.665, 0.11, 0.20)),
    ),
    Case(
        6,
        "like TC4, with the concavity change in the first half (near g1)",
        ((0, 0, 0.22), (0.68, 0.03, -0.08)),
        ((0, 0, -0.20), (0.68, 0.03, 0.08)),
    ),
]

# Fig. 9 (BMDeform, L = 0.50 m): the cable starts far from the desired shape.
FIG9 = [
    Case(
        1,
        "a straight cable moved up and bent into an arc",
        ((0.0, -0.25, 0.0), (0.50, -0.25, 0.0)),
        ((0.05, 0.10, 0.30), (0.50, 0.10, -0.30)),
    ),
    Case(
        2,
        "an arc moved across and turned into an S shape",
        ((0.0, -0.20, 0.40), (0.46, -0.20, -0.40)),
        ((0.10, 0.15, -0.45), (0.57, 0.22, -0.20)),
    ),
    Case(
        3,
        "a strong inflection: an arc moved up and bent into a sharp S",
        ((0.0, -0.22, 0.30), (0.48, -0.22, -0.30)),
        ((0.05, 0.05, 0.65), (0.49, 0.19, 0.65)),
    ),
    Case(
        4,
        "a C shape moved and opened into a wide arc the other way",
        ((0.05, -0.10, 0.90), (0.40, -0.10, -0.90)),
        ((0.10, 0.25, -0.30), (0.575, 0.25, 0.30)),
    ),
    Case(
        5,
        "a straight cable translated and slightly bent: the easiest case",
        ((0.0, -0.20, 0.0), (0.50, -0.20, 0.0)),
        ((0.10, 0.05, 0.15), (0.59, 0.05, -0.15)),
    ),
    Case(
        6,
        "a slightly bent cable rotated by about 45 degrees and bent the other way",
        ((0.0, -0.22, 0.25), (0.48, -0.22, -0.25)),
        ((0.05, -0.15, 0.70), (0.38, 0.20, 0.90)),
    ),
]


def _hermite_guess(cable: Cable, poses: np.ndarray) -> np.ndarray:
    """Segment angles of a cubic Hermite curve between the poses, resampled to N points."""
    p1, p2 = poses[0, :2], poses[1, :2]
    t1, t2 = unit(poses[0, 2]), unit(poses[1, 2])
    s = np.linspace(0.0, 1.0, 400)[:, None]
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    curve = h00 * p1 + h10 * cable.length * t1 + h01 * p2 + h11 * cable.length * t2
    return segment_angles(resample_by_arclength(curve, cable.points))


def _shapes(cable: Cable, case: Case) -> tuple[np.ndarray, np.ndarray]:
    model = ElasticaModel(cable.points, cable.segment_length)
    start = np.array(case.initial, float)
    goal = np.array(case.goal, float)
    eq = model.solve(start, _hermite_guess(cable, start))
    initial = eq.points
    for fraction in np.linspace(0.0, 1.0, 41)[1:]:
        eq = model.continue_to(eq, start + (goal - start) * fraction)
    softest = model.softest_mode(eq)
    if softest < MIN_SOFTEST_MODE:
        raise RuntimeError(
            f"TC{case.tc}: the desired shape is close to a fold (softest mode "
            f"{softest:.3f} < {MIN_SOFTEST_MODE}); pick other goal poses"
        )
    return initial, eq.points


def check_model_gap(task: Task) -> float:
    """The mean error (mm) of the MuJoCo chain's best fit to `task`'s desired shape; raises
    RuntimeError above MAX_MODEL_GAP_MM."""
    gap = best_error(task, chain_statics(task, CHAIN_SEGMENTS))["e_mean_mm"]
    if not gap <= MAX_MODEL_GAP_MM:
        raise RuntimeError(
            f"{task.name}: the {CHAIN_SEGMENTS}-capsule chain cannot take the desired shape "
            f"(best e_mean {gap:.2f} mm > {MAX_MODEL_GAP_MM} mm); pick gentler goal poses"
        )
    return gap


def make_tasks() -> list[Task]:
    tasks = []
    for case in FIG5:
        initial, desired = _shapes(CABLE_70, case)
        one_arm = case.initial[0] == case.goal[0]
        for setup in ("UIDeform", "BIDeform"):
            unreachable = setup == "UIDeform" and not one_arm
            note = (
                " End 1 must rotate, which UIDeform cannot: expected to fail."
                if unreachable
                else ""
            )
            tasks.append(
                _task(
                    f"{setup.lower()}-tc{case.tc}",
                    setup,
                    f"Fig. 5 TC{case.tc}: {case.description}.{note}",
                    CABLE_70,
                    initial,
                    desired,
                    unreachable,
                )
            )
    for case in FIG9:
        initial, desired = _shapes(CABLE_50, case)
        tasks.append(
            _task(
                f"bmdeform-tc{case.tc}",
                "BMDeform",
                f"Fig. 9 TC{case.tc}: {case.description}.",
                CABLE_50,
                initial,
                desired,
                False,
            )
        )
    for task in tasks:
        if task.setup != "UIDeform":
            check_model_gap(task)
    return tasks


def _task(name, setup, description, cable, initial, desired, unreachable) -> Task:
    data = {
        "name": name,
        "setup": setup,
        "description": description,
        "cable": asdict(cable),  # the field names are the schema's
        "shape": {"initial": initial.tolist(), "desired": desired.tolist()},
    }
    if unreachable:
        data["expect_unreachable"] = True
    return task_from_dict(data, f"<generated {name}>")


def write_tasks(directory: str | Path | None = None) -> list[Path]:
    """Write the shipped tasks into `directory` (default: the package's task folder)."""
    directory = Path(directory) if directory is not None else resources.tasks_dir()
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for task in make_tasks():
        path = directory / f"{task.name}.toml"
        path.write_text(
            "# Made by `mjcable make-tasks` (mjcable/experiments/taskgen.py); "
            "edit the poses there.\n" + task_to_toml(task)
        )
        paths.append(path)
    return paths
