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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from scipy.linalg import eigh
from scipy.optimize import least_squares
from scipy.signal import find_peaks

from mjcable.cables import mjchain
from mjcable.cables.mass_spring import MassSpringCable
from mjcable.core.geometry import poses_from_shape, resample_by_arclength, wrap_angle
from mjcable.core.task import Cable
from mjcable.plants import mujoco_flex as flexrod
from mjcable.validation import references as ref

#: The paper's cable (Table 1 / the shipped tasks): L = 0.7 m, d = 4 mm, E = 100 MPa,
#: rho = 0.02 kg/m. ``points`` is replaced per resolution.
VALIDATION_CABLE = Cable(
    length=0.7,
    points=20,
    diameter=0.004,
    youngs_modulus=100e6,
    damping=25.0,
    linear_density=0.02,
)

RESOLUTIONS = (10, 20, 40, 80)
QUICK_RESOLUTIONS = (10, 20, 40)
#: The resolution the done-when tolerances apply at.
CHECK_N = 20

SMALL_LOAD = 1e-3  # P L^2 / (E I): linear theory holds to ~1e-7
LARGE_LOAD = 3.0  # P L^2 / (E I): tip rotation 56.5 degrees
COMPRESSION = 0.2  # clamped-clamped ends pushed together by 20 % of L

#: Done-when tolerances (at N = CHECK_N, corrected ends, continuum law).
TOLERANCES = {
    "1-cantilever-small-load": 2e-3,  # relative tip deflection
    "2-cantilever-large-load": 2e-3,  # tip position error / L
    "3-buckling": 5e-3,  # shape error / L
    "4-frequency-1": 5e-3,  # relative
}
MIN_ORDER = 1.8
MAX_STRAIN = 1e-3  # case 5

CASE_TITLES = {
    "1-cantilever-small-load": "Cantilever, small tip load: tip deflection vs P L^3 / (3 E I)",
    "2-cantilever-large-load": "Cantilever, large tip load (56.5 deg): tip vs the elastica",
    "2-cantilever-large-load-shape": "Cantilever, large tip load: shape vs the elastica",
    "3-buckling": "Clamped-clamped buckling (ends 20 % of L closer): shape vs the elastica",
    "4-frequency-1": "Cantilever, first natural frequency vs Euler-Bernoulli",
    "4-frequency-2": "Cantilever, second natural frequency vs Euler-Bernoulli",
    "5-stretch": "Largest strain while replaying each shipped task's path",
    "6-convergence": "Fitted convergence order over N = 10, 20, 40, 80",
    "7-bending-law": "Bending law: k = 3 E I / l (paper) next to E I / l (continuum)",
    "8-cross-model": "Cross-model statics: mass-spring vs MuJoCo chain at the desired poses",
}


def tolerance_for(case: str, end: str, law: str, n: int | None) -> float | None:
    """The done-when bound for this record, or None where the issue sets none."""
    if end == "corrected" and law == "continuum" and n == CHECK_N:
        return TOLERANCES.get(case)
    return None


def record(
    case: str,
    model: str,
    n: int | None,
    value: float,
    *,
    end: str | None = None,
    law: str | None = None,
    tolerance: float | None | str = "default",
    unit: str = "",
    quantity: str = "",
    lower_bound: bool = False,
    **extra: Any,
) -> dict[str, Any]:
    """One result. ``tolerance="default"``: :func:`tolerance_for`. ``lower_bound``: passed means
    error >= tolerance (convergence orders)."""
    if tolerance == "default":
        tolerance = tolerance_for(case, end or "", law or "", n)
    error = float(value) if lower_bound else abs(float(value))
    passed = None
    if tolerance is not None:
        passed = bool(error >= tolerance) if lower_bound else bool(error <= tolerance)
    out: dict[str, Any] = {
        "case": case,
        "model": model,
        "n": n,
        "error": error,
        "tolerance": tolerance,
        "passed": passed,
        "value": float(value),
        "unit": unit,
        "quantity": quantity,
        "end_treatment": end,
        "bending_law": law,
    }
    out.update(extra)
    return out


# ---------------------------------------------------------------------------------------------
# Models


class MassSpringModel:
    """:class:`MassSpringCable` on :data:`VALIDATION_CABLE` with N points."""

    name = "mass-spring"

    def __init__(self, cable: Cable = VALIDATION_CABLE, stiffness_factor: float = 1.0):
        self.cable = cable
        self.stiffness_factor = float(stiffness_factor)

    def _cable(self, n: int) -> Cable:
        return replace(self.cable, points=int(n))

    def _model(self, n: int, end: str, law: str, held=(True, True)) -> MassSpringCable:
        return MassSpringCable.from_cable(
            self._cable(n),
            bending_law=law,
            clamp=end,
            held=held,
            joint_factors=np.full(n - 2, self.stiffness_factor),
        )

    def spacing(self, n: int, end: str) -> float:
        return self.cable.length / (n - 1)

    def arc_lengths(self, n: int, end: str) -> np.ndarray:
        return np.arange(n) * self.spacing(n, end)

    def cantilever(self, n: int, end: str, law: str, load: tuple[float, float]) -> np.ndarray:
        """(n, 2) points of the cantilever (clamped at the origin along +x) under the dead tip
        load ``load`` in units of E I / L^2."""
        L, ei = self.cable.length, self.cable.bending_rigidity
        m = self._model(n, end, law, held=(True, False))
        c0 = np.c_[np.linspace(0.0, L, n), np.zeros(n)]
        f = np.zeros((n, 2))
        f[-1] = np.asarray(load, float) * ei / L**2
        big = float(np.hypot(*load)) > 0.5
        return m.equilibrium(c0, poses_from_shape(c0), f, substeps=8 if big else 1)

    def buckled(self, n: int, end: str, law: str, compression: float) -> tuple[np.ndarray, dict]:
        L = self.cable.length
        m = self._model(n, end, law)
        s = np.linspace(0.0, 1.0, n)
        guess = L * np.c_[(1 - compression) * s, 0.15 * (1 - np.cos(2 * np.pi * s))]
        poses = np.array([[0.0, 0.0, 0.0], [(1 - compression) * L, 0.0, 0.0]])
        pts = m.equilibrium(guess, poses)
        return pts, {}

    def frequencies(self, n: int, end: str, law: str, modes: int = 2) -> np.ndarray:
        """Lowest transverse natural frequencies (rad/s) of the linearised cantilever."""
        m = self._model(n, end, law, held=(True, False))
        L = self.cable.length
        c = np.c_[np.linspace(0.0, L, n), np.zeros(n)]
        dfdc, _ = m.jacobians(c, np.zeros((n, 2)))
        free_pts = np.setdiff1d(np.arange(n), m.driven)
        dofs = np.sort(np.r_[2 * free_pts, 2 * free_pts + 1])
        K = -dfdc[np.ix_(dofs, dofs)]
        K = 0.5 * (K + K.T)
        mass = np.repeat(m.masses[free_pts], 2)
        w2, vec = eigh(K, np.diag(mass))
        transverse = (vec[1::2] ** 2 * mass[1::2, None]).sum(axis=0) / (
            (vec**2) * mass[:, None]
        ).sum(axis=0)
        w2 = w2[transverse > 0.99]
        return np.sqrt(w2[:modes])


@dataclass
class SettleInfo:
    steps: int
    residual: float  # max |qvel| * tau at the end
    end_gap_m: float = 0.0
    end_gap_rad: float = 0.0


class MujocoChainModel:
    """The :mod:`mjcable.cables.mjchain` capsule chain on :data:`VALIDATION_CABLE` with M capsules.

    ``armature``: joint armature (kg m^2); 0 (default) validates the chain's own inertia, None
    takes the plants' default (:attr:`mjchain.ChainParams.joint_armature`)."""

    name = "mujoco"

    def __init__(
        self,
        cable: Cable = VALIDATION_CABLE,
        stiffness_factor: float = 1.0,
        armature: float | None = 0.0,
    ):
        self.cable = cable
        self.stiffness_factor = float(stiffness_factor)
        self.armature = armature

    def params(self, n: int, end: str, law: str, **over: Any) -> mjchain.ChainParams:
        c = self.cable
        factors = None
        if self.stiffness_factor != 1.0:
            factors = (self.stiffness_factor,) * (int(n) - 1)
        base = dict(
            segments=int(n),
            bending_law=law,
            end_treatment=end,
            armature=self.armature,
            joint_factors=factors,
            gravcomp=0.0,
        )
        base.update(over)
        return mjchain.ChainParams.from_cable(c, **base)

    def spacing(self, n: int, end: str) -> float:
        return self.params(n, end, "continuum").joint_spacing

    def arc_lengths(self, n: int, end: str) -> np.ndarray:
        return np.r_[0.0, np.cumsum(self.params(n, end, "continuum").segment_lengths)]

    def _build(self, params, points=None, held: bool = False, dt: float = 1e-3):
        spec = mujoco.MjSpec()
        spec.modelname = "mjcable_validation"
        opt = spec.option
        opt.timestep = dt
        opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        opt.gravity = [0.0, 0.0, 0.0]
        opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
        holder = None
        if held:
            L = self.cable.length
            spec.worldbody.add_body(name="holder", pos=[(1 - COMPRESSION) * L, 0.0, 0.0])
            holder = "holder"
        handles = mjchain.add_chain(spec, spec.worldbody, params, points, holder=holder)
        model = spec.compile()
        data = mujoco.MjData(model)
        if points is not None:
            mjchain.set_shape(model, data, handles)
        mujoco.mj_forward(model, data)
        return model, data, handles

    def _static_params(self, n, end, law, clamped: bool):
        # Statics do not depend on inertia: the plants' default armature (with none, the weld
        # to a static holder does not come to rest at these steps).
        p = self.params(n, end, law, armature=None)
        ei, rho, L = p.bending_rigidity, p.linear_density, p.length
        if clamped:
            w1 = p.first_mode_frequency
        else:
            w1 = ref.cantilever_frequencies(ei * (3.0 if law == "paper" else 1.0), rho, L, 1)[0]
        tau = 2.0 / (w1 * math.sqrt(self.stiffness_factor))
        # one damping value for all joints: b = k tau (the joints are alike)
        return replace(p, damping=float(p.joint_stiffness.mean() * tau)), tau

    def _settle(self, model, data, handles, tau, force=None, max_tau: float = 400.0):
        tip = model.site(handles.tip_site).id
        body = model.body(handles.bodies[-1]).id
        f3 = None if force is None else np.r_[force, 0.0]
        zero = np.zeros(3)
        steps, chunk = 0, 20
        limit = int(max_tau * tau / model.opt.timestep)
        residual = math.inf
        while steps < limit:
            for _ in range(chunk):
                if f3 is not None:
                    data.qfrc_applied[:] = 0.0
                    mujoco.mj_applyFT(
                        model, data, f3, zero, data.site_xpos[tip], body, data.qfrc_applied
                    )
                mujoco.mj_step(model, data)
            steps += chunk
            residual = float(np.abs(data.qvel).max()) * tau
            if residual < 1e-11:
                break
        mujoco.mj_forward(model, data)
        if not residual < 1e-8:
            raise RuntimeError(f"MuJoCo chain did not settle in {steps} steps ({residual:.3g})")
        gap = mjchain.end_gap(model, data, handles)
        return SettleInfo(steps, residual, gap[0], gap[1])

    def cantilever(self, n: int, end: str, law: str, load: tuple[float, float]) -> np.ndarray:
        p, tau = self._static_params(n, end, law, clamped=False)
        model, data, h = self._build(p, dt=tau / 10.0)
        L, ei = self.cable.length, self.cable.bending_rigidity
        self.last_settle = self._settle(
            model, data, h, tau, force=np.asarray(load, float) * ei / L**2
        )
        return mjchain.chain_points(model, data, h)

    def buckled(self, n: int, end: str, law: str, compression: float) -> tuple[np.ndarray, dict]:
        if compression != COMPRESSION:
            raise ValueError("the holder is placed for COMPRESSION")
        p, tau = self._static_params(n, end, law, clamped=True)
        L = self.cable.length
        s = np.linspace(0.0, 1.0, 201)
        guess = L * np.c_[(1 - compression) * s, 0.15 * (1 - np.cos(2 * np.pi * s))]
        model, data, h = self._build(p, points=guess, held=True, dt=tau / 40.0)
        info = self._settle(model, data, h, tau)
        self.last_settle = info
        return mjchain.chain_points(model, data, h), {
            "end_gap_m": info.end_gap_m,
            "end_gap_rad": info.end_gap_rad,
        }

    def _in_plane(self, model, handles) -> np.ndarray:
        return np.array([model.joint(j).dofadr[0] + 2 for j in handles.joints])

    def linear_system(self, n: int, end: str, law: str) -> tuple[np.ndarray, np.ndarray]:
        """(K, M) of the straight cantilever on the in-plane rotation DoFs: MuJoCo's mass
        matrix and the central difference of its passive force (damping off)."""
        p = self.params(n, end, law, damping=0.0)
        model, data, h = self._build(p)
        z = self._in_plane(model, h)
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        q0 = data.qpos.copy()
        K = np.zeros((z.size, z.size))
        eps = 1e-7
        for col, i in enumerate(z):
            f = []
            for sgn in (1.0, -1.0):
                v = np.zeros(model.nv)
                v[i] = sgn * eps
                q = q0.copy()
                mujoco.mj_integratePos(model, q, v, 1.0)
                data.qpos[:] = q
                mujoco.mj_forward(model, data)
                f.append(data.qfrc_passive[z].copy())
            K[:, col] = -(f[0] - f[1]) / (2 * eps)
        return 0.5 * (K + K.T), full[np.ix_(z, z)]

    def frequencies(self, n: int, end: str, law: str, modes: int = 2) -> np.ndarray:
        K, M = self.linear_system(n, end, law)
        return np.sqrt(eigh(K, M, eigvals_only=True)[:modes])

    def simulated_frequencies(
        self, n: int, end: str, law: str, periods: float = 10.0, modes: int = 2
    ) -> tuple[np.ndarray, dict]:
        """Frequencies (rad/s) fitted to the simulated tip history, damping off (see the module
        docstring). Returns (omega[:modes], info)."""
        p = self.params(n, end, law, damping=0.0)
        K, M = self.linear_system(n, end, law)
        w_max = float(np.sqrt(eigh(K, M, eigvals_only=True)[-1]))
        dt = 0.8 / w_max  # semi-implicit Euler is stable below 2 / omega_max
        model, data, h = self._build(p, dt=dt)
        L, ei = self.cable.length, self.cable.bending_rigidity
        # small static deflection of a tip load (linear theory: joint moment P (L - s_j))
        P = SMALL_LOAD * ei / L**2
        s_j = np.cumsum(p.segment_lengths)[:-1]
        mjchain.set_shape(model, data, h, angles=-P * (L - s_j) / p.joint_stiffness)
        mujoco.mj_forward(model, data)
        tip = model.site(h.tip_site).id
        w_ref = ref.cantilever_frequencies(ei, p.linear_density, L, 1)[0]
        period = 2 * math.pi / w_ref
        stride = max(1, int(period / (1200 * dt)))  # ~ 1200 samples per first period
        samples = int(periods * period / (dt * stride))
        y = np.empty(samples)
        for i in range(samples):
            mujoco.mj_step(model, data, nstep=stride)
            y[i] = data.site_xpos[tip, 1]
        t = dt * stride * np.arange(1, samples + 1)
        w = fit_frequencies(t, y, modes + 1)
        return w[:modes], {"timestep": dt, "samples": samples, "simulated_s": float(t[-1])}


def fit_frequencies(t: np.ndarray, y: np.ndarray, count: int) -> np.ndarray:
    """The ``count`` lowest angular frequencies in the signal y(t): peaks of a zero-padded,
    Hann-windowed FFT (prominence > e^6 in the log spectrum, i.e. not side lobes), refined by
    a least-squares fit of a constant plus a sum of sinusoids (variable projection)."""
    dt = float(t[1] - t[0])
    spec = np.abs(np.fft.rfft((y - y.mean()) * np.hanning(y.size), 16 * y.size))
    freq = np.fft.rfftfreq(16 * y.size, dt) * 2 * math.pi
    peaks, _ = find_peaks(np.log(spec + 1e-300), prominence=6.0)
    w0 = np.sort(freq[peaks])[:count]
    if w0.size == 0:
        raise RuntimeError("no spectral peak found")

    def basis(w):
        cols = [np.ones_like(t)]
        for wi in w:
            cols += [np.cos(wi * t), np.sin(wi * t)]
        return np.stack(cols, axis=1)

    def residual(w):
        B = basis(w)
        coef, *_ = np.linalg.lstsq(B, y, rcond=None)
        return (B @ coef - y) / (np.abs(y).max() + 1e-300)

    fit = least_squares(residual, w0, x_scale=w0, xtol=1e-14, ftol=1e-14, gtol=1e-14)
    return np.sort(fit.x)


class FlexRodModel:
    """MuJoCo's 1-D flex rod (:mod:`mjcable.plants.mujoco_flex`) on :data:`VALIDATION_CABLE`
    with n elements (spacing L / n; "paper" ends: the first edge rigid in the clamp,
    "corrected": a ghost vertex GHOST h behind the clamp).

    Statics are simulated to rest like the chain's: ``discrete`` integrator (the only implicit
    one that takes rod elasticity), Rayleigh damping b = tau = 2 / omega_1 of the cantilever
    (every mode critically damped or more). The edges are kept at length by a soft equality
    whose residual grows as (timestep x highest rod frequency)^2 times the axial force
    (measured: strain 8e-3 at n = 80 with steps of tau / 10), so the steps are tau / (20 n) and
    the equality's time constant a tenth of a step (strain < 1e-6; ``last_strain``)."""

    name = "mujoco-flex"

    def __init__(self, cable: Cable = VALIDATION_CABLE, stiffness_factor: float = 1.0):
        self.cable = cable
        self.stiffness_factor = float(stiffness_factor)
        self.last_settle: SettleInfo | None = None
        self.last_strain = 0.0

    def params(self, n: int, end: str, law: str, **over: Any) -> flexrod.RodParams:
        factor = (3.0 if law == "paper" else 1.0) * self.stiffness_factor
        cable = replace(self.cable, youngs_modulus=self.cable.youngs_modulus * factor)
        return flexrod.RodParams.from_cable(cable, elements=int(n), end_treatment=end, **over)

    def spacing(self, n: int, end: str) -> float:
        return self.cable.length / int(n)

    def arc_lengths(self, n: int, end: str) -> np.ndarray:
        return np.arange(int(n) + 1) * self.spacing(n, end)

    def _tau(self, law: str) -> float:
        ei = self.cable.bending_rigidity * (3.0 if law == "paper" else 1.0) * self.stiffness_factor
        w1 = ref.cantilever_frequencies(ei, self.cable.linear_density, self.cable.length, 1)[0]
        return 2.0 / w1

    def _build(self, p, dt: float, held: bool = False, integrator: str = "discrete"):
        spec = mujoco.MjSpec()
        spec.modelname = "mjcable_validation_flex"
        opt = spec.option
        opt.timestep = dt
        opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
        opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
        opt.gravity = [0.0, 0.0, 0.0]
        end = None
        if held:  # a heavy holder on an x slide, at x = L in qpos0 (a straight rest rod)
            body = spec.worldbody.add_body(name="holder", pos=[self.cable.length, 0.0, 0.0])
            body.mass = 100.0
            body.inertia = [1.0, 1.0, 1.0]
            body.explicitinertial = True
            body.add_joint(name="holder_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
            end = "holder"
        handles = flexrod.add_rod(spec, p, "world", end)
        model = spec.compile()
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        return model, data, handles

    def _static(self, n: int, end: str, law: str, held: bool):
        tau = self._tau(law)
        dt = 4.0 * tau / int(n) ** 2
        p = self.params(n, end, law, damping=tau, edge_timeconst=0.1 * dt)
        return (*self._build(p, dt, held=held), tau)

    def _settle(self, model, data, handles, tau, force=None, hold=None, max_tau=100.0):
        rod = np.concatenate(
            [
                model.joint(f"{b}_{c}").dofadr
                for b in handles.vertex_bodies
                if b not in ("world", "holder")
                for c in "xyz"
            ]
        )
        if force is not None:
            data.xfrc_applied[model.body(handles.vertex_bodies[-1]).id, :2] = force
        steps, chunk = 0, 20
        limit = int(max_tau * tau / model.opt.timestep)
        residual = math.inf
        while steps < limit:
            for _ in range(chunk):
                if hold is not None:  # the holder stays put
                    data.qpos[hold[0]], data.qvel[hold[1]] = hold[2], 0.0
                mujoco.mj_step(model, data)
            steps += chunk
            residual = float(np.abs(data.qvel[rod]).max()) * tau
            if residual < 1e-10:
                break
        if hold is not None:
            data.qpos[hold[0]], data.qvel[hold[1]] = hold[2], 0.0
        mujoco.mj_forward(model, data)
        warned = [
            mujoco.mjtWarning(i).name for i in range(len(data.warning)) if data.warning[i].number
        ]
        if warned or not residual < 1e-8:
            raise RuntimeError(
                f"MuJoCo flex rod did not settle in {steps} steps ({residual:.3g}; {warned})"
            )
        pts = flexrod.rod_vertices(model, data, handles)[:, :2]
        lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        self.last_strain = float(np.abs(lengths / handles.params.spacing - 1.0).max())
        self.last_settle = SettleInfo(steps, residual)
        return pts

    def cantilever(self, n: int, end: str, law: str, load: tuple[float, float]) -> np.ndarray:
        model, data, h, tau = self._static(n, end, law, held=False)
        L, ei = self.cable.length, self.cable.bending_rigidity
        return self._settle(model, data, h, tau, force=np.asarray(load, float) * ei / L**2)

    def buckled(self, n: int, end: str, law: str, compression: float) -> tuple[np.ndarray, dict]:
        model, data, h, tau = self._static(n, end, law, held=True)
        L, p = self.cable.length, h.params
        s = np.linspace(0.0, 1.0, 201)
        guess = L * np.c_[(1 - compression) * s, 0.15 * (1 - np.cos(2 * np.pi * s))]
        start, rest = flexrod.layout(p, guess), p.reference()
        for i, body in enumerate(h.vertex_bodies):
            if body not in ("world", "holder"):
                adr = model.joint(f"{body}_x").qposadr[0]
                data.qpos[adr : adr + 2] = start[i] - rest[i]
        j = model.joint("holder_x")
        pts = self._settle(model, data, h, tau, hold=(j.qposadr[0], j.dofadr[0], -compression * L))
        return pts, {"strain": self.last_strain}

    def linear_system(self, n: int, end: str, law: str) -> tuple[np.ndarray, np.ndarray]:
        """(K, M) of the straight cantilever on the free vertices' transverse (y) DoFs: MuJoCo's
        mass matrix and the central difference of its passive force (damping off). In linear
        theory the axial DoFs decouple (and the edges' equality holds them)."""
        p = self.params(n, end, law, damping=0.0)
        model, data, h = self._build(p, 1e-3)
        ys = np.array([model.joint(f"{b}_y").dofadr[0] for b in h.vertex_bodies if b != "world"])
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        q0 = data.qpos.copy()
        K = np.zeros((ys.size, ys.size))
        eps = 1e-7
        for col, i in enumerate(ys):
            f = []
            for sgn in (1.0, -1.0):
                data.qpos[:] = q0
                data.qpos[i] += sgn * eps  # slide joints: qpos and dof indices agree
                mujoco.mj_forward(model, data)
                f.append(data.qfrc_passive[ys].copy())
            K[:, col] = -(f[0] - f[1]) / (2 * eps)
        return 0.5 * (K + K.T), full[np.ix_(ys, ys)]

    def frequencies(self, n: int, end: str, law: str, modes: int = 2) -> np.ndarray:
        K, M = self.linear_system(n, end, law)
        return np.sqrt(eigh(K, M, eigvals_only=True)[:modes])

    def simulated_frequencies(
        self, n: int, end: str, law: str, periods: float = 10.0, modes: int = 2
    ) -> tuple[np.ndarray, dict]:
        """Frequencies (rad/s) fitted to the simulated tip history, damping off: ``Euler`` (the
        rod's forces explicit, no numerical damping) at 0.5 / omega_max, released from the
        linear static deflection of a small tip load."""
        K, M = self.linear_system(n, end, law)
        w_max = float(np.sqrt(eigh(K, M, eigvals_only=True)[-1]))
        dt = 0.5 / w_max
        p = self.params(n, end, law, damping=0.0, edge_timeconst=2 * dt)
        model, data, h = self._build(p, dt, integrator="Euler")
        L, ei = self.cable.length, self.cable.bending_rigidity
        P = SMALL_LOAD * ei / L**2
        rest = p.reference()
        for i, body in enumerate(h.vertex_bodies):
            if body != "world":
                x = rest[i, 0]
                data.qpos[model.joint(f"{body}_y").qposadr[0]] = -P * x**2 * (3 * L - x) / (6 * ei)
        mujoco.mj_forward(model, data)
        tip = model.body(h.vertex_bodies[-1]).id
        w_ref = ref.cantilever_frequencies(ei, p.linear_density, L, 1)[0]
        period = 2 * math.pi / w_ref
        stride = max(1, int(period / (1200 * dt)))
        samples = int(periods * period / (dt * stride))
        y = np.empty(samples)
        for i in range(samples):
            mujoco.mj_step(model, data, nstep=stride)
            y[i] = data.xpos[tip, 1]
        t = dt * stride * np.arange(1, samples + 1)
        w = fit_frequencies(t, y, modes + 1)
        return w[:modes], {"timestep": dt, "samples": samples, "simulated_s": float(t[-1])}


MODELS = {
    "mass-spring": MassSpringModel,
    "mujoco": MujocoChainModel,
    "mujoco-flex": FlexRodModel,
}


# ---------------------------------------------------------------------------------------------
# Cases 1-4 (one record per call)


def _ei_l(model) -> tuple[float, float]:
    return model.cable.bending_rigidity, model.cable.length


def case_small_load(model, n: int, end: str, law: str, tolerance="default") -> dict:
    """Case 1: relative tip deflection error against P L^3 / (3 E I)."""
    ei, L = _ei_l(model)
    pts = model.cantilever(n, end, law, (0.0, -SMALL_LOAD))
    exact = ref.cantilever_tip_deflection(SMALL_LOAD * ei / L**2, L, ei)
    value = -pts[-1, 1] / exact - 1.0
    return record(
        "1-cantilever-small-load",
        model.name,
        n,
        value,
        end=end,
        law=law,
        tolerance=tolerance,
        unit="relative",
        quantity="tip deflection / (P L^3 / 3EI) - 1",
        spacing=model.spacing(n, end),
    )


def case_large_load(model, n: int, end: str, law: str, tolerance="default") -> list[dict]:
    """Case 2: tip position error / L and the largest point error / L against the elastica
    (points compared at their own arc length)."""
    ei, L = _ei_l(model)
    pts = model.cantilever(n, end, law, (0.0, -LARGE_LOAD))
    sol = ref.cantilever_elastica(-LARGE_LOAD)
    s = model.arc_lengths(n, end) / L
    tip = float(np.linalg.norm(pts[-1] / L - sol.tip))
    shape = float(np.linalg.norm(pts / L - sol.shape(s), axis=1).max())
    common = dict(end=end, law=law, spacing=model.spacing(n, end), unit="of L")
    return [
        record(
            "2-cantilever-large-load",
            model.name,
            n,
            tip,
            tolerance=tolerance,
            quantity="|tip - elastica tip| / L",
            points=(pts / L).tolist(),
            **common,
        ),
        record(
            "2-cantilever-large-load-shape",
            model.name,
            n,
            shape,
            tolerance=None,
            quantity="max_i |c_i - r(s_i)| / L",
            **common,
        ),
    ]


def case_buckling(model, n: int, end: str, law: str, tolerance="default") -> dict:
    """Case 3: largest point error / L against the buckled elastica."""
    _, L = _ei_l(model)
    pts, info = model.buckled(n, end, law, COMPRESSION)
    sol = ref.buckled_elastica(COMPRESSION)
    s = model.arc_lengths(n, end) / L
    err = float(np.linalg.norm(pts / L - sol.shape(s), axis=1).max())
    return record(
        "3-buckling",
        model.name,
        n,
        err,
        end=end,
        law=law,
        tolerance=tolerance,
        unit="of L",
        quantity="max_i |c_i - r(s_i)| / L",
        spacing=model.spacing(n, end),
        points=(pts / L).tolist(),
        **info,
    )


def case_frequencies(model, n: int, end: str, law: str, tolerance="default") -> list[dict]:
    """Case 4: relative errors of the first two cantilever frequencies (eigenproblem)."""
    ei, L = _ei_l(model)
    w = model.frequencies(n, end, law)
    w_ref = ref.cantilever_frequencies(ei, model.cable.linear_density, L)
    method = "eigenproblem of the linearised model"
    extra = {}
    if getattr(model, "armature", 0.0) != 0.0:
        extra["armature"] = "plant default" if model.armature is None else model.armature
    out = []
    for k in range(2):
        case = f"4-frequency-{k + 1}"
        out.append(
            record(
                case,
                model.name,
                n,
                w[k] / w_ref[k] - 1.0,
                end=end,
                law=law,
                tolerance=tolerance if k == 0 else None,
                unit="relative",
                quantity=f"omega_{k + 1} / omega_{k + 1},EB - 1",
                spacing=model.spacing(n, end),
                omega=float(w[k]),
                omega_reference=float(w_ref[k]),
                method=method,
                **extra,
            )
        )
    return out


# ---------------------------------------------------------------------------------------------
# Case 6: convergence orders


def fitted_order(spacing: list[float], errors: list[float]) -> float:
    """Least-squares slope of log(error) against log(spacing); NaN if an error is not finite
    (a failed solve) or fewer than two spacings differ."""
    e = np.asarray(errors, float)
    if not np.all(np.isfinite(e)) or np.unique(spacing).size < 2:
        return math.nan
    h = np.log(np.asarray(spacing, float))
    e = np.log(np.maximum(e, 1e-300))
    return float(np.polyfit(h, e, 1)[0])


def convergence_records(records: list[dict]) -> list[dict]:
    """One order record per (case, model, end treatment, bending law, method) of cases 1-4
    swept over the resolutions. The corrected ends with the continuum law must reach
    :data:`MIN_ORDER`; the paper's discretisation is reported."""
    groups: dict[tuple, list[dict]] = {}
    for r in records:
        if r["case"][0] in "1234" and r.get("sweep", True):
            key = (r["case"], r["model"], r["end_treatment"], r["bending_law"], r.get("method"))
            groups.setdefault(key, []).append(r)
    out = []
    for (case, model, end, law, method), rs in groups.items():
        rs = sorted(rs, key=lambda r: r["n"])
        if len(rs) < 3:
            continue
        order = fitted_order([r["spacing"] for r in rs], [r["error"] for r in rs])
        judged = end == "corrected" and law == "continuum" and not rs[0].get("variant")
        tol = MIN_ORDER if judged else None
        out.append(
            record(
                "6-convergence",
                model,
                None,
                order,
                end=end,
                law=law,
                tolerance=tol,
                lower_bound=True,
                unit="order",
                quantity=f"fitted order of {case}",
                of_case=case,
                method_of=method,
                resolutions=[r["n"] for r in rs],
                errors=[r["error"] for r in rs],
            )
        )
    return out


# ---------------------------------------------------------------------------------------------
# Case 7: the bending law


def bending_law_records(models: dict[str, Any], n: int = CHECK_N) -> list[dict]:
    """Both laws at N = n with corrected ends: cases 1, 2, 3 and the first frequency. Reported
    (tolerance None); :func:`law_verdict` says which law matches."""
    out = []
    for name, m in models.items():
        for law in ("continuum", "paper"):
            rows = [
                case_small_load(m, n, "corrected", law, tolerance=None),
                case_large_load(m, n, "corrected", law, tolerance=None)[0],
                case_buckling(m, n, "corrected", law, tolerance=None),
                case_frequencies(m, n, "corrected", law, tolerance=None)[0],
            ]
            for r in rows:
                r.pop("points", None)
                out.append(
                    record(
                        "7-bending-law",
                        name,
                        n,
                        r["value"],
                        end="corrected",
                        law=law,
                        tolerance=None,
                        unit=r["unit"],
                        quantity=f"{r['case']}: {r['quantity']}",
                        of_case=r["case"],
                    )
                )
    return out


def law_verdict(records: list[dict]) -> dict[str, str]:
    """model -> the law whose errors (cases 1, 2, 4) are all within the done-when bounds."""
    out = {}
    for model in sorted({r["model"] for r in records if r["case"] == "7-bending-law"}):
        good = []
        for law in ("continuum", "paper"):
            rs = [
                r
                for r in records
                if r["case"] == "7-bending-law" and r["model"] == model and r["bending_law"] == law
            ]
            ok = all(
                r["error"] <= TOLERANCES[r["of_case"]] for r in rs if r["of_case"] in TOLERANCES
            )
            if ok and rs:
                good.append(law)
        out[model] = " and ".join(good) if good else "neither"
    return out


# ---------------------------------------------------------------------------------------------
# Cases 5 and 8: the shipped tasks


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
    points (mjchain.measure). ``variants``: end treatments to use on both (the plants' default
    is "paper"). Reported, not judged."""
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
            mj = MujocoCablePlant(start, end_treatment=end)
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
