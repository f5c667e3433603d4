"""The plants' own quasi-static models: the discrete elastica
(:class:`~mjcable.cables.shape_model.ElasticaModel`) that a simulated cable settles to, its
``[plant]`` mismatch and its discretisation included. The oracle (:mod:`mjcable.experiments.oracle`)
takes them from a plant's ``statics()``.
"""

from __future__ import annotations

import numpy as np

from mjcable.cables.chain_params import ChainParams
from mjcable.cables.shape_model import ElasticaModel
from mjcable.core.task import Task


def plant_statics(task: Task) -> ElasticaModel:
    """The quasi-static model of the *simulated* cable, `[plant]` mismatch included: what an
    oracle that knew the plant's stiffness scatter and rest angles would use."""
    n = task.cable.points
    return ElasticaModel(
        n,
        task.cable.segment_length,
        task.mismatch.joint_factors(n - 2),
        np.full(n - 2, task.mismatch.natural_curvature),
    )


def chain_statics(task: Task, segments: int = 20) -> ElasticaModel:
    """The quasi-static model of the MuJoCo chain with "paper" ends (the plants' default), the
    task's ``[plant]`` mismatch included: M capsules of L/M, one joint at each inner node, end
    capsules along the grippers' phi. That is the discrete elastica with M + 1 points and the
    chain's joint stiffnesses and rest angles (a chain of N - 1 capsules *is* the planner's
    model)."""
    params = ChainParams.from_task(task, segments=segments, end_treatment="paper")
    k = params.joint_stiffness
    return ElasticaModel(
        segments + 1, task.cable.length / segments, k / k.mean(), params.rest_angle_array
    )


#: Weight of the stiff joints that stand for a rigid capsule in :func:`corrected_chain_statics`,
#: relative to the chain's mean joint: the capsule then bends 1/RIGID_WEIGHT as much as a joint.
RIGID_WEIGHT = 1e4


def corrected_chain_statics(task: Task, segments: int = 20) -> ElasticaModel:
    """The quasi-static model of the MuJoCo chain with "corrected" ends, the task's ``[plant]``
    mismatch included. Its capsules are L/(M-1) long but the end ones half that, so its nodes
    are not evenly spaced; on the half-length grid (2M - 1 points, spacing L/(2M-2)) they are:
    every other point is a chain node (a joint with the chain's stiffness and rest angle), and
    the points between are the middles of the inner capsules, held straight by joints
    :data:`RIGID_WEIGHT` times stiffer. The grid's polyline is the chain's, so the N points the
    plant measures along it (by arc length) are a fixed linear map of the model's points."""
    params = ChainParams.from_task(task, segments=segments, end_treatment="corrected")
    k = params.joint_stiffness / params.joint_stiffness.mean()
    weights = np.full(2 * segments - 3, RIGID_WEIGHT)
    weights[0::2] = k  # grid joints 1, 3, ..., 2M - 3 are the chain's nodes 1 .. M - 1
    rest = np.zeros(2 * segments - 3)
    rest[0::2] = params.rest_angle_array
    return ElasticaModel(2 * segments - 1, task.cable.length / (2 * segments - 2), weights, rest)


def held_chain_statics(
    task: Task, params, *, planar: bool, on_table: bool, friction: float = 0.0
) -> ElasticaModel | None:
    """The statics of a MuJoCo plant's chain (`params`, a
    :class:`~mjcable.cables.chain_params.ChainParams`): :func:`chain_statics` ("paper" ends) or
    :func:`corrected_chain_statics`, for a chain in its plane (hinges) or lying on a
    frictionless table (whose normal forces only balance gravity). None where that is not its
    statics: on a table with friction (friction makes them path-dependent), a floating
    ball-joint chain (it may leave its plane), "grasp" ends, or fewer than 4 capsules."""
    if params.segments < 4 or params.end_treatment == "grasp":
        return None
    if (on_table and friction != 0.0) or (not on_table and not planar):
        return None
    if params.end_treatment == "corrected":
        return corrected_chain_statics(task, params.segments)
    return chain_statics(task, params.segments)
