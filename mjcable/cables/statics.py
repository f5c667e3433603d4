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


def held_chain_statics(task: Task, params, *, planar: bool, on_table: bool) -> ElasticaModel | None:
    """:func:`chain_statics` for a MuJoCo plant's chain (`params`, a
    :class:`~mjcable.cables.chain_params.ChainParams`), or None where that is not its statics: on
    a table (friction makes them path-dependent), with ball joints (the cable may leave its plane),
    with other than "paper" ends, or with fewer than 4 capsules (too few for the model)."""
    if on_table or not planar or params.end_treatment != "paper" or params.segments < 4:
        return None
    return chain_statics(task, params.segments)
