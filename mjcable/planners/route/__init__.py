"""The `route` planner: plans a gripper path through the cable's stable equilibria, then follows it.

Algorithm 1's profiles interpolate the initial and desired shapes point by point; midway they are
often shapes the cable cannot take (an arch that must become a U passes through a straight,
full-length profile, the taut bifurcation). This planner searches instead, on its own shape model
(:class:`~mjcable.cables.shape_model.ElasticaModel`: shape only, no stiffness magnitudes, never the
plant), for a path of poses along which the cable's equilibrium can be followed by continuation:

1. **Goal.** The desired shape's own end poses
   (:func:`~mjcable.core.geometry.poses_from_shape`), its angles on the 2 pi sheet of the
   measured shape, the setup's fixed coordinates kept; the equilibrium there nearest the desired
   shape, then a Levenberg-Marquardt refinement over the free coordinates (on a finer or
   mismatched cable the exact poses differ).
2. **Edges** are checked by continuation in substeps (`substep` l_s, `substep_rad`) with the
   checks a task generator applies to its paths: no snap (a substep that moves some point more
   than `snap` l_s is split in four, up to three times; a move that stays that large over 1/64
   of a substep is a jump off the branch), stable with margin from folds (softest mode >=
   `min_mode`), slack (end distance <= `max_chord` L, pulled no more than `max_stretch` L),
   every point inside :data:`mjcable.core.workspace.BOX`, grippers >= `min_gap` apart and turned
   no more than :data:`mjcable.core.workspace.MAX_ABS_PHI`, no self-crossing. Limits the measured
   start or the goal itself breaks are relaxed to their own values. An edge reaches its goal
   only on the goal's branch: the shape continued to the goal poses must match the goal
   equilibrium within `branch_mm` (the same poses can hold an arch and a U). Every substep is
   also followed on the same elastica with each segment split in two, which must pass the same
   snap, fold-margin (scaled with the segment length squared) and branch tests: a fold's place
   depends on the discretisation, and near a cusp of the fold set a path that passes around
   the fold on the N-point model can cross it on a finer or continuous cable. A search that
   finds no such path searches again on the model alone (the method says so).
3. **Search**, cheapest first: (a) the straight pose line; (b) fixed waypoint families (one end
   or one kind of coordinate first; pull the ends apart, turn one end after the other, come
   back; for inversions, nearly taut, the ends turned toward the start's bulge, then one after
   the other toward the goal's; push the ends together first), the waypoints the path does not
   need dropped afterwards; (c) RRT-Connect in the free pose coordinates with continuation as
   steering, a start tree and a goal tree (edges without snaps or folds are reversible; trees
   meet only where their shapes agree), goal-biased, seeded (`seed`), capped by
   `max_iterations`, then shortcut-smoothed. The path found is replayed forward from the start,
   which also makes the profiles. Every edge follows the branch with a fail-fast Newton
   (:class:`~mjcable.planners.route.follower.Follower`), not :meth:`ElasticaModel.solve`, whose
   globalised fallback finds where a snapping cable lands but costs 10-30 ms a call. A wall-clock
   cap (`max_plan_s`) is only a safety net: the iteration cap ends a search first, so runs stay
   deterministic; hitting it is recorded. When nothing reaches the goal, the plan falls back to
   Algorithm 1's profiles, executed by the `equilibrium` planner, with the reason recorded.
4. **Profiles** are the equilibria along the path, one wherever some point has moved `lam`
   (None: 0.5 l_s) since the last and one at every waypoint; the last is the desired shape.
   Each keeps its planned poses (:meth:`RoutePlanner.planned`).

Execution (:meth:`RoutePlanner.plan`), closed loop on the measured shape:

- The runner passes the profiles it was given, in order; the stage is found by identity (by
  the nearest profile otherwise). The poses move along the planned path, straight from one
  planned pose to the next (the path is piecewise linear in the poses, so this is the checked
  path), all coordinates scaled together so that each stays within its step bound, never past
  the current stage's planned pose; the last leg ends in an exponential approach
  (`approach_s`). Once the stage's pose is reached (on the last leg: once the model's shape
  there is within `handover_mm` of the goal, or the measured error stops improving), the
  remaining error to the profile is closed by an inner
  :class:`~mjcable.planners.equilibrium.EquilibriumPlanner` (bounded least squares on the exact
  model Jacobian), which also closes the loop on the desired shape in the last stage.
- While moving along the path, the model's equilibrium is followed at the commanded poses.
  When the measured shape is more than `replan_mm` (mean) from it and settles, on the model,
  onto another branch (twice in a row, 10 control steps apart; once, right after a relaxation
  on the way, below: a relaxed cable is at rest, not in the middle of a snap), the cable has
  left the planned branch: the planner searches again from there and the current poses (at
  most `max_replans` times). The runner cannot take new profiles, so after a replan the planner
  follows its own new path to its end whatever stage the runner is in, then closes the loop on
  the desired shape; the runner's remaining intermediate stages end by stalling once the poses
  stop moving, and its last stage (the desired shape) is the same in both.
- Along a replanned path, and along the plan while the runner is in its last stage, the
  planner is busy until its closed loop takes over: the errors the runner's stall rule watches
  need not fall meanwhile (a path that flips a branch first moves away from the stage
  profiles; a cable that friction holds behind the model nears the goal by less than the rule
  asks), and the stage timeouts still bound them. The last leg hands the cable to the closed
  loop once the model's shape is within `handover_mm` of the goal or the measured error has
  not improved for 20 control steps.
- On a table, friction holds the cable behind the equilibrium the grippers move it along, and
  the lag grows from leg to leg until it is dragged across a fold. At each planned pose but
  the last, where the measured shape is farther than `relax_mm` (mean, less the measurement's
  own scatter) from the model's equilibrium there, the grippers first dither about the pose
  and hold (the refinement's relaxation, below), and that stage's closed loop is left out:
  it would drag the cable again; the runner's stall rule ends the stage. One that frees the
  cable only in part (still more than `relax_mm` off, but by at most 3/4 of the lag before)
  is repeated, up to three at a pose; while the runner is in its last stage a relaxation
  starts only where it ends 2 s before the stage's timeout. The branch followed
  stays the model's equilibrium at the pose, so a relaxation that snapped the cable leads to
  a replan like any other snap; so does one that leaves the cable bowed the other way (a
  straight cable dragged sideways across the table bows backward, and friction holds it on
  the model's other branch).

Refinement (`refine_iterations`, 8 by default; 0 turns it off): where the last stage's closed
loop has not bettered the measured error by 1 % for 20 control steps and it is above
`refine_mm`, the grippers (first moved back to the plan's goal poses with `refine_from` "goal",
the default) dither so that the cable relaxes to its equilibrium at their poses (on a table,
friction holds it where the loop dragged it), then take Newton steps on the relaxed shapes
(:mod:`~mjcable.planners.route.refine`); the planner is busy meanwhile
(:meth:`~mjcable.planners.base.Planner.busy`). Afterwards it holds the poses the refinement kept
where their relaxed error is no larger (to 1 um) than the measured error it started from;
otherwise the closed loop takes the cable back from where it is. It ends, at the latest, 2 s
before the runner's stage timeout (the context's `stage_timeout_s`), which would fail the run
whatever its error.

The shape model (`model_ends`, `model_resolution`): the paper's N-point elastica, its end
segments along the grippers' phi (eqs. 6-7), is the mass-spring cable's own statics. A MuJoCo
chain, like any continuous rod, is clamped by its end *tangents*: with `model_ends` "rod" the
model is :class:`~mjcable.cables.shape_model.ElasticaModel`'s second-order rod clamp,
`model_resolution` (3) segments per measured one, its every k-th point compared with the
measured ones. "auto", the default, takes the clamp whose equilibrium is nearer the measured
initial shape (the rod's on a tie, as for a straight cable), and switches from the paper's to
the rod's where the identification below finds that the rod's predicts the shapes at rest
better. Everything above (goal, edges, search, closed loop, refinement) runs on that model.

Identification (`identify_rounds`, 4 by default; 0 turns it off; only for a cable whose
measured end chords lie along the grippers' phi at the start, within 0.01 rad, as the model's
clamp does: not a MuJoCo chain, measured between its nodes, 0.04-0.3 rad off): where the last
stage's closed loop stalls the same way more than 0.05 mm from the desired shape, the grippers hold
still until the cable rests (its points move less than 0.01 mm in 0.5 s, within 4 s), and the
closed loop's model is fitted to the shapes measured at rest so far (the initial one and each
such stall): the joint weights and rest angles that make them equilibria
(:mod:`~mjcable.planners.route.identify`; shape ratios only, no stiffness magnitude). A fit that
predicts those shapes at least twice as well as the nominal model, and within 0.5 mm (mean),
steers the closed loop from there, and the planner is busy until it stalls again. A cable not
at rest (one creeping on a table with friction), or hidden points (filled in by a model), end
the identification and the loop goes on.
A cable that neither the nominal model nor a fit predicts within 0.5 mm before any fit was kept
(a finer chain) ends it too: on "auto", the rod's clamp steers from there where it predicts
those shapes better than both; otherwise the grippers hold where the loop stalled (a stalled
loop kept going after the hold drifted into a snap), or any refinement starts. A loop with the
nominal Jacobian on a cable with scattered joints stops where the *model's* error gradient
vanishes; with the fitted one, where the cable's does. Up to `identify_rounds` rounds, then any
refinement.

The modules: :mod:`~mjcable.planners.route.goal` (1), :mod:`~mjcable.planners.route.checks`
(2, with :mod:`~mjcable.planners.route.follower`), :mod:`~mjcable.planners.route.search` (3),
:mod:`~mjcable.planners.route.planner` (the options, 4) and
:mod:`~mjcable.planners.route.execution` (execution), :mod:`~mjcable.planners.route.refine`
(refinement), :mod:`~mjcable.planners.route.identify` (identification).
"""

from __future__ import annotations

from mjcable.planners.route.planner import RoutePlanner

__all__ = ["RoutePlanner"]
