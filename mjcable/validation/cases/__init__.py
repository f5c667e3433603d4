"""The validation cases, each run on each cable model; every result is one plain-dict record.

Models
------
:class:`MassSpringModel` wraps :class:`mjcable.cables.mass_spring.MassSpringCable` (resolution ``n``
= its number of points N, spacing l_s = L / (N - 1)); :class:`MujocoChainModel` wraps the capsule
chain of :mod:`mjcable.cables.mjchain` (``n`` = its number of capsules M; joint spacing L / M with
"paper" ends, L / (M - 1) with "corrected" ones). Each takes the end treatment ("paper": the first
segment held rigid, eqs. 6-7; "corrected": second order, see the model modules) and the bending law
("continuum": k = E I / l; "paper": eq. 35's k = 3 E I / l) per call, and a ``stiffness_factor``
that scales every joint (a deliberately wrong model for the tests).

How each model is measured
--------------------------
* Statics, mass-spring: :meth:`MassSpringCable.equilibrium` (Newton on the potential energy, a
  dead tip load as an external point force on c_N; the free end has ``held=(True, False)``).
* Statics, MuJoCo: the chain is simulated to rest (gravity off, the tip load applied at the tip
  site every step with ``mj_applyFT``, a static holder body welded to the tip for the buckled
  case). Statics do not depend on inertia or damping, so the joints get Kelvin-Voigt damping
  b_j = k_j tau with tau = 2 / omega_1 (every mode over- or critically damped, all decaying at
  >= 1 / tau), ``implicitfast`` steps of tau / 10 (cantilever) or tau / 40 (clamped-clamped:
  the weld's stiffness is tied to the time step), run until max |qvel| tau < 1e-11.
* Frequencies, mass-spring: the generalised eigenproblem K x = omega^2 M x of the linearised
  model at the straight cantilever (K = -df/dc from the model's exact Jacobian, M its lumped
  masses) on the free degrees of freedom, transverse modes only. The model's backward Euler
  damps every mode (numerically, even at k_d = 0), so a time history would measure the
  integrator, not the model.
* Frequencies, MuJoCo: the same eigenproblem with MuJoCo's own joint-space mass matrix
  (``mj_fullM``) and stiffness (central differences of ``qfrc_passive`` with damping off), on
  the in-plane rotation DoFs; and, at one resolution, a check in the time domain: damping off,
  released from a small static deflection, ``implicitfast`` at a step well inside the chain's
  stability limit, the tip's y history fitted by a sum of sinusoids (started from the peaks of a
  zero-padded, Hann-windowed FFT). The validated chain has no joint armature (``armature=0``):
  the plants' default armature (5 % of the clamped first mode's inertia, there for numerical
  stiffness) is reported beside it.

Errors are non-negative (``error``); ``value`` keeps the sign where there is one. A record's
``tolerance`` is None where the issue sets no bound (other resolutions, the paper's
discretisation, the paper's law): those are reported, never judged (``passed`` None).

The cases live by family: :mod:`~mjcable.validation.cases.base` (the cable, loads, bounds,
:func:`record`), :mod:`~mjcable.validation.cases.models` and
:mod:`~mjcable.validation.cases.mujoco_models` (the models), :mod:`~mjcable.validation.cases.beam`
(cases 1-4, 6, 7) and :mod:`~mjcable.validation.cases.tasks` (cases 5, 8).
"""

from __future__ import annotations

from mjcable.validation.cases.base import (
    CASE_TITLES,
    CHECK_N,
    COMPRESSION,
    LARGE_LOAD,
    MAX_STRAIN,
    MIN_ORDER,
    QUICK_RESOLUTIONS,
    RESOLUTIONS,
    SMALL_LOAD,
    TOLERANCES,
    VALIDATION_CABLE,
    record,
    tolerance_for,
)
from mjcable.validation.cases.beam import (
    bending_law_records,
    case_buckling,
    case_frequencies,
    case_large_load,
    case_small_load,
    convergence_records,
    fitted_order,
    law_verdict,
)
from mjcable.validation.cases.models import MassSpringModel, SettleInfo
from mjcable.validation.cases.mujoco_models import FlexRodModel, MujocoChainModel, fit_frequencies
from mjcable.validation.cases.tasks import (
    cross_model_records,
    rod_reference,
    shipped_tasks,
    stretch_records,
)

MODELS = {
    "mass-spring": MassSpringModel,
    "mujoco": MujocoChainModel,
    "mujoco-flex": FlexRodModel,
}

__all__ = [
    "CASE_TITLES",
    "CHECK_N",
    "COMPRESSION",
    "LARGE_LOAD",
    "MAX_STRAIN",
    "MIN_ORDER",
    "MODELS",
    "QUICK_RESOLUTIONS",
    "RESOLUTIONS",
    "SMALL_LOAD",
    "TOLERANCES",
    "VALIDATION_CABLE",
    "FlexRodModel",
    "MassSpringModel",
    "MujocoChainModel",
    "SettleInfo",
    "bending_law_records",
    "case_buckling",
    "case_frequencies",
    "case_large_load",
    "case_small_load",
    "convergence_records",
    "cross_model_records",
    "fit_frequencies",
    "fitted_order",
    "law_verdict",
    "record",
    "rod_reference",
    "shipped_tasks",
    "stretch_records",
    "tolerance_for",
]
