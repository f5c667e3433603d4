"""The physics model of the `mujoco-iiwa` plant: the arms' scene with the plant's solver
settings, its contacts (only the cable with the table, and only on the table), and the cable
chain (:mod:`mjcable.cables.mjchain`), rigid in arm 1's gripper and welded to arm 2's.

The same spec first compiles to the IK's model (arms, grippers and collision proxies, no
cable), then becomes the physics model: the arms' physics contacts are off (the IK keeps them
apart), the table top lies a cable radius below the task plane, and the chain is added.
"""

from __future__ import annotations

import mujoco

from mjcable.cables import mjchain
from mjcable.cables.chain_params import (
    CONTACT_SOLIMP,
    CONTACT_SOLREF,
    SOLVER_TOLERANCE,
    ChainParams,
)
from mjcable.core.task import Task
from mjcable.errors import ConfigError, PlantFailure
from mjcable.plants.iiwa.scene import CABLE_RGBA, CHAIN_FRAME, TABLE_BIT, load_scene_spec


def scene_spec(timestep: float) -> mujoco.MjSpec:
    """The scene (:func:`~mjcable.plants.iiwa.scene.load_scene_spec`) with the plant's physics
    step `timestep` (s) and solver settings."""
    spec = load_scene_spec()
    spec.option.timestep = timestep
    # PGS in the (6-row) constraint space is ~1.6x faster here than Newton in the 71-dof
    # joint space, with the same weld residual; dense Jacobians suit this small problem.
    spec.option.solver = mujoco.mjtSolver.mjSOL_PGS
    spec.option.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
    autoreset = getattr(mujoco.mjtDisableBit, "mjDSBL_AUTORESET", None)
    if autoreset is not None:  # report a divergence instead of silently resetting
        spec.option.disableflags |= int(autoreset)
    return spec


def set_contacts(
    spec: mujoco.MjSpec,
    proxies: dict[str, list[str]],
    plane_z: float,
    radius: float,
    friction: float,
    on_table: bool,
) -> mujoco.MjsGeom:
    """Turn the IK's collision `proxies` off, put the table top at `plane_z` - `radius` (the
    cable's axis in the plane) with sliding `friction`, and set the contact solver: Newton
    with elliptic cones (as the mujoco plant) for a cable `on_table` with friction, no
    contacts at all for a floating cable. Returns the table geom."""
    for names in proxies.values():
        for name in names:
            spec.geom(name).contype = spec.geom(name).conaffinity = 0
    table = spec.geom("table")
    table.pos = [table.pos[0], table.pos[1], plane_z - radius - table.size[2]]
    table.friction = [friction, 0.005, 0.0001]
    table.solimp = list(CONTACT_SOLIMP)  # as the cable's (MuJoCo mixes the two)
    table.solref = list(CONTACT_SOLREF)
    if on_table and friction > 0:
        spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
        spec.option.tolerance = SOLVER_TOLERANCE
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    elif not on_table:
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    return table


def chain_params(
    task: Task,
    *,
    segments: int,
    bending_law: str,
    end_treatment: str,
    on_table: bool,
    friction: float,
    poisson_ratio: float = 0.3,
    table_contacts: str = "nodes",
) -> ChainParams:
    """The chain's parameters for `task`: gravity compensated and without contacts when it
    floats, touching the table (:data:`~mjcable.plants.iiwa.scene.TABLE_BIT`) when
    `on_table`. A task the chain cannot represent raises ConfigError."""
    try:
        return ChainParams.from_task(
            task,
            segments=segments,
            bending_law=bending_law,
            end_treatment=end_treatment,
            gravcomp=0.0 if on_table else 1.0,
            contype=TABLE_BIT if on_table else 0,
            conaffinity=0,
            friction=friction,
            poisson_ratio=poisson_ratio,
            table_contacts=table_contacts,
        )
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def add_cable(spec: mujoco.MjSpec, task: Task, params: ChainParams) -> mjchain.ChainHandles:
    """Add the chain along the task's initial shape, rooted in arm 1's gripper and welded to
    arm 2's at their chain frames, its end capsules along the grasp angles. A shape the chain
    cannot be laid along raises PlantFailure."""
    grasp = task.grasp_poses()
    try:
        return mjchain.add_chain(
            spec,
            spec.body("arm1/gripper"),
            params,
            task.initial,
            end_angles=(float(grasp[0, 2]), float(grasp[1, 2])),
            holder="arm2/gripper",
            prefix="cable",
            rgba=CABLE_RGBA,
            root_pose=CHAIN_FRAME,
            tip_pose=CHAIN_FRAME,
        )
    except ValueError as exc:
        raise PlantFailure(f"cannot lay the chain along the initial shape: {exc}") from None


def frictionless_support(
    spec: mujoco.MjSpec, table: mujoco.MjsGeom, handles: mjchain.ChainHandles
) -> None:
    """A frictionless table: one constraint row per contact (condim 1) of the table and of
    every chain capsule."""
    table.condim = 1
    for name in handles.bodies:
        for geom in spec.body(name).geoms:
            geom.condim = 1
