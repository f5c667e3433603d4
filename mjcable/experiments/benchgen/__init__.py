"""Benchmark tasks reachable by construction (`mjcable make-benchmark`).

:mod:`~mjcable.experiments.benchgen.paths` follows a path on a cable model with every check,
:mod:`~mjcable.experiments.benchgen.families` draws each family's waypoints,
:mod:`~mjcable.experiments.benchgen.generate` makes the tasks and writes them.

Each task starts from an equilibrium of a cable model at random grasp poses and follows a random
pose path, in small substeps of branch continuation, to the desired shape: the equilibrium where
the path ends. Only the setup's free coordinates move (UIDeform: end 2; BIDeform: end 1 only
turns, end 2 is free; BMDeform: all six), so a planner that follows the path exists.

Models (``--model``): ``mass-spring``, the N-point discrete elastica the `equilibrium` planner
also uses (:class:`~mjcable.cables.shape_model.ElasticaModel`); ``mujoco``, the statics of the
MuJoCo plants' default 20-capsule chain, second-order ends
(:func:`~mjcable.cables.statics.corrected_chain_statics`, a 39-point half-length grid with rigid
capsule middles: the chain on a frictionless table; the published reconfig-table-chain set);
``mujoco-paper-ends``, the chain with the
paper's rigid end capsules (:func:`~mjcable.cables.statics.chain_statics`, a 21-point elastica;
the published reconfig-chain set). The chain models are observed at the task's N points evenly
spaced by arc length, as the MuJoCo plants measure them. Their fold margin and bend limit count
the chain's flexible joints, not the grid's.

The path is rejected, and another drawn, if at any substep:

* the solve snaps: the largest point move exceeds SNAP_RATIO times the move the branch's
  Jacobian predicts for that pose change (plus a floor), or the solve fails or lands on an
  unstable equilibrium;
* the cable comes close to a fold: the softest mode of the potential, scaled to the task's N
  (it falls as 1 / (segments)^2 for the same cable), is below taskgen.MIN_SOFTEST_MODE;
* it goes taut (end distance > TAUT_FRACTION * L, or the stiff end spring pulled beyond the
  planners' MAX_STRETCH_FRACTION) or the grippers come closer than workspace.MIN_GRIPPER_GAP
  (0.30 m, what the arms need; not the 0.12 m first asked for);
* a cable point leaves :data:`mjcable.core.workspace.BOX` or a gripper pose fails
  :func:`mjcable.core.workspace.pose_reachable` (the initial poses with ``start``: each gripper on
  its arm's side);
* the cable crosses itself (:func:`mjcable.core.geometry.self_intersects` on the model's points) or
  bends tighter than :func:`mjcable.core.shape_rules.curvature_limit` at a joint of the model;

and at the end if the desired shape is within the family's MIN_CHANGE_MM (mean point distance)
of the initial one, is not what the family promises, or the task fails
:func:`mjcable.core.task.task_from_dict`. Each task file gives its initial grasp poses
(``shape.initial_poses``): on the ``mujoco`` model the end chords of the N observed points are
not the grippers' angles (by up to 0.29 rad measured on strongly bent ends).

Poses are built from a chord: end 1 at p1 (UIDeform, BIDeform) or the chord's centre
(BMDeform), the chord's direction psi and length D, and each end's angle to the chord, a1 and a2
(a1 > 0 > a2: an arch bulging to the left of the chord, "up" for psi = 0; a1 < 0 < a2: a U;
a1 and a2 of one sign: an S). UIDeform and BIDeform use the 0.70 m cable with end 1 near the
origin, BMDeform the 0.50 m cable centred between the arms' bases (the shipped tasks' cables);
D starts in U(0.78, 0.93) L (U(a, b): uniform). Families, with their random parameters:

* ``gentle`` (every setup): from a random bend (a1, a2 in U(-0.4, 0.4)), each free coordinate
  nudged (angles +-0.3 rad, D +-0.04 L, psi +-0.1 rad, BMDeform's centre +-3 cm);
* ``inversion`` (BIDeform, BMDeform; UIDeform cannot turn end 1, and with its tangent held an
  arch can only become a U by snapping through): an arch (a = U(0.3, 0.7)) becomes a U or back
  through a shallow S: the chord lengthens to (1 - delta) L, delta in U(0.02, 0.06), the ends
  go to +-k sqrt(delta), k in U(2.35, 2.6), one end then the other turns over, and the chord
  shortens again to the mirrored bend (see :func:`_inversion` for why k);
* ``c-to-s`` (every setup): a C (a1 = -a2, a in U(0.3, 0.6)) becomes an S (one end turned to
  the other side, to U(0.8, 1.2) a, the chord not shortening) or back; UIDeform turns end 2,
  the others either end;
* ``rotation`` (BMDeform): the whole cable turned about its chord's centre by U(30, 90) degrees
  either way while its bend changes (gentle nudges, end 1 +-0.3 rad more), in legs of at most
  15 degrees;
* ``translation`` (BMDeform): the whole cable moved U(0.1, 0.3) m in a random direction (its
  centre staying in x 0.2-0.5 m, y +-0.15 m) while its bend changes, in three legs;
* ``end-rotation`` (every setup): one end (UIDeform: end 2; else either) turned by |dphi| in
  U(0.8, 1.5) rad "with" the bulge, from an S to a C, ending 0.3-0.9 rad from the chord, the
  chord shortened by up to 0.08 L.

A shape must also be what its family promises (:func:`bend_sides`): an inversion goes from a C
to the mirror C, c-to-s between a C and an S (points within OUTCOME_FLOOR L of the chord count
on neither side).

A task file carries its family, the model it was made on, its own seed (the path is
reproducible from it alone), its difficulty and its generating poses (the waypoints the path
runs through in straight lines of pose space; the oracle's, never a planner's) in the optional
``[benchmark]`` table (:class:`mjcable.core.task.BenchmarkInfo`). Difficulty: the gripper
translation along the path (both ends summed, m), the total |dphi| (rad), the largest |theta_j -
theta_{j-1}| of the N observed points along the path and the least slack 1 - (largest end distance)
/ L. Task ``i`` of a benchmark has setup and family ``combos[i % len(combos)]`` (setups outer,
families inner, the order of SETUPS and FAMILIES) and draws from ``default_rng(seed_i)``, seed_i
from ``SeedSequence([seed, i])``: no task depends on another; the same seed gives byte-identical
files.
"""

from mjcable.experiments.benchgen.families import FAMILIES, FAMILY_SETUPS, MIN_CHANGE_MM, waypoints
from mjcable.experiments.benchgen.generate import (
    GenerationFailed,
    cable_for,
    combos,
    make_benchmark,
    make_task,
    stderr_progress,
    task_seed,
    write_benchmark,
)
from mjcable.experiments.benchgen.paths import (
    MODELS,
    TAUT_FRACTION,
    PathRejected,
    Statics,
    follow,
    replay,
    start,
    statics_for,
)

__all__ = [
    "FAMILIES",
    "FAMILY_SETUPS",
    "MIN_CHANGE_MM",
    "MODELS",
    "TAUT_FRACTION",
    "GenerationFailed",
    "PathRejected",
    "Statics",
    "cable_for",
    "combos",
    "follow",
    "make_benchmark",
    "make_task",
    "replay",
    "start",
    "statics_for",
    "stderr_progress",
    "task_seed",
    "waypoints",
    "write_benchmark",
]
