"""Cases 5 and 8, on the shipped tasks: stretch while replaying each path, and the two plants
side by side at the desired poses."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from mjcable.cables.mass_spring import MassSpringCable
from mjcable.core.geometry import poses_from_shape, resample_by_arclength, wrap_angle
from mjcable.core.task import Cable
from mjcable.validation.cases.base import (
    MAX_STRAIN,
    record,
)


def shipped_tasks(directory: Path | None = None, limit: int | None = None):
    """The shipped tasks (the package's, or those in `directory`); ``limit``: one per setup,
    at most that many in all (quick runs)."""
    from mjcable.core.task import find_tasks, load_task
    from mjcable.resources import tasks_dir

    tasks = [load_task(p) for p in find_tasks(directory or tasks_dir())]
    if limit is not None:
        picked, seen = [], set()
        for t in tasks:
            if t.setup not in seen:
                picked.append(t)
                seen.add(t.setup)
        tasks = picked[:limit]
    return tasks


def stretch_records(tasks, plants=("mass-spring", "mujoco"), settle_s: float = 1.0) -> list[dict]:
    """Case 5: each plant (default options) replays the task's Algorithm 1 path: the grasp poses
    of every intermediate profile in turn, each leg as fast as the planners' velocity bounds eta
    allow (Table 1), then holds the last poses for ``settle_s``. The plant's own largest strain
    (mass-spring: max |l_i / l_s - 1| after every step; MuJoCo: the weld's gap at gripper 2 over
    l_s, after every move) must stay below :data:`MAX_STRAIN`."""
    from mjcable.core.path import generate_path
    from mjcable.errors import PlantFailure
    from mjcable.planners import DEFAULT_ETA
    from mjcable.plants import make_plant

    eta = np.asarray(DEFAULT_ETA, float).reshape(2, 3)
    out = []
    for task in tasks:
        profiles = generate_path(task.initial, task.desired, task.cable.segment_length)
        waypoints = [poses_from_shape(p) for p in profiles]
        for name in plants:
            plant = make_plant(name, task)
            pose = plant.poses()
            failure = None
            try:
                for w in waypoints:
                    d = w - pose
                    d[:, 2] = wrap_angle(d[:, 2])
                    duration = max(0.01, math.ceil(float(np.max(np.abs(d) / eta)) / 0.01) * 0.01)
                    plant.move(w, duration)
                    pose = w
                plant.move(pose, settle_s)
            except PlantFailure as exc:
                failure = str(exc)
            diag = plant.diagnostics()
            strain = float(diag["max_strain"]) if failure is None else math.inf
            out.append(
                record(
                    "5-stretch",
                    name,
                    task.cable.points if name == "mass-spring" else diag.get("segments"),
                    strain,
                    tolerance=MAX_STRAIN,
                    unit="strain",
                    quantity="largest strain while replaying the task's path",
                    task=task.name,
                    sim_time_s=float(plant.time),
                    failure=failure,
                    end_treatment=diag.get("clamp", diag.get("end_treatment")),
                    bending_law=diag.get("bending_law"),
                )
            )
    return out


def rod_reference(desired: np.ndarray, cable: Cable, points: int = 81) -> np.ndarray:
    """The continuum rod's equilibrium at the grasp poses of ``desired``: the mass-spring model
    with corrected ends and the continuum law at ``points`` points (shape error ~1e-4 L, case 3),
    started from ``desired`` resampled by arc length."""
    m = MassSpringCable.from_cable(replace(cable, points=points), clamp="corrected")
    guess = resample_by_arclength(np.asarray(desired, float), points)
    return m.equilibrium(guess, poses_from_shape(desired))


def cross_model_records(tasks, settle_s: float = 4.0, variants=("paper",)) -> list[dict]:
    """Case 8: both plants start at the task's desired shape, are held at its grasp poses
    (geometry.poses_from_shape(desired)) for ``settle_s`` and then for 1 s more (the change in
    that second is reported as ``unsettled_m``); the MuJoCo chain is measured at the task's N
    points (mjchain.measure). ``variants``: end treatments to use on both (the mass-spring's
    default is "paper", the chain's "corrected"). The chain lies on a frictionless table: these
    are equilibria, and friction would hold the cable short of its own (the friction study
    measures by how much). Reported, not judged."""
    from mjcable.plants.mass_spring import MassSpringPlant
    from mjcable.plants.mujoco_cable import MujocoCablePlant

    out = []
    for task in tasks:
        rod = rod_reference(task.desired, task.cable)
        start = replace(task, initial=task.desired.copy())
        poses = poses_from_shape(task.desired)
        L = task.cable.length
        for end in variants:
            ms = MassSpringPlant(start, clamp=end)
            mj = MujocoCablePlant(start, end_treatment=end, friction=0.0)
            shapes = {}
            unsettled = 0.0
            for key, plant in (("mass-spring", ms), ("mujoco", mj)):
                plant.move(poses, settle_s)
                before = plant.measure()
                plant.move(poses, 1.0)
                shapes[key] = plant.measure()
                unsettled = max(unsettled, float(np.abs(shapes[key] - before).max()))
            diff = np.linalg.norm(shapes["mass-spring"] - shapes["mujoco"], axis=1)
            out.append(
                record(
                    "8-cross-model",
                    "mass-spring vs mujoco",
                    task.cable.points,
                    float(diff.max()),
                    end=end,
                    law="continuum",
                    tolerance=None,
                    unit="m",
                    quantity="max_i |c_i(mass-spring) - c_i(mujoco)|",
                    task=task.name,
                    relative_to_length=float(diff.max() / L),
                    segments=mj.params.segments,
                    unsettled_m=unsettled,
                    from_desired_m={
                        k: float(np.linalg.norm(v - task.desired, axis=1).max())
                        for k, v in shapes.items()
                    },
                    from_rod_m={
                        k: float(
                            np.linalg.norm(v - resample_by_arclength(rod, len(v)), axis=1).max()
                        )
                        for k, v in shapes.items()
                    },
                    shapes={k: v.tolist() for k, v in shapes.items()},
                    desired=task.desired.tolist(),
                )
            )
    return out
