"""The MuJoCo models as the validation cases measure them: the capsule chain and the 1-D flex
rod (see :mod:`mjcable.validation.cases`)."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import mujoco
import numpy as np
from scipy.linalg import eigh
from scipy.optimize import least_squares
from scipy.signal import find_peaks

from mjcable.cables import flex_rod as flexrod
from mjcable.cables import mjchain
from mjcable.cables.chain_params import ChainParams
from mjcable.core.task import Cable
from mjcable.validation import references as ref
from mjcable.validation.cases.base import (
    COMPRESSION,
    SMALL_LOAD,
    VALIDATION_CABLE,
)
from mjcable.validation.cases.models import SettleInfo, buckling_guess


class MujocoChainModel:
    """The :mod:`mjcable.cables.mjchain` capsule chain on :data:`VALIDATION_CABLE` with M capsules.

    ``armature``: joint armature (kg m^2); 0 (default) validates the chain's own inertia, None
    takes the plants' default (:attr:`ChainParams.joint_armature`)."""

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

    def params(self, n: int, end: str, law: str, **over: Any) -> ChainParams:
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
        return ChainParams.from_cable(c, **base)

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

        def push() -> None:
            if f3 is not None:
                data.qfrc_applied[:] = 0.0
                mujoco.mj_applyFT(
                    model, data, f3, zero, data.site_xpos[tip], body, data.qfrc_applied
                )

        steps, residual = _run_to_rest(model, data, tau, max_tau, 1e-11, push, slice(None))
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
        guess = buckling_guess(L, compression, 201)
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

        def rotate(q0: np.ndarray, i: int, by: float) -> None:
            v = np.zeros(model.nv)
            v[i] = by
            q = q0.copy()
            mujoco.mj_integratePos(model, q, v, 1.0)
            data.qpos[:] = q

        return _linearised(model, data, z, rotate)

    def frequencies(self, n: int, end: str, law: str, modes: int = 2) -> np.ndarray:
        return _eigenfrequencies(*self.linear_system(n, end, law))[:modes]

    def simulated_frequencies(
        self, n: int, end: str, law: str, periods: float = 10.0, modes: int = 2
    ) -> tuple[np.ndarray, dict]:
        """Frequencies (rad/s) fitted to the simulated tip history, damping off (see the module
        docstring). Returns (omega[:modes], info)."""
        p = self.params(n, end, law, damping=0.0)
        w_max = float(_eigenfrequencies(*self.linear_system(n, end, law))[-1])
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
        return _ring_down(model, data, lambda: data.site_xpos[tip, 1], dt, w_ref, periods, modes)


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

        def keep_holder() -> None:
            if hold is not None:  # the holder stays put
                data.qpos[hold[0]], data.qvel[hold[1]] = hold[2], 0.0

        steps, residual = _run_to_rest(model, data, tau, max_tau, 1e-10, keep_holder, rod)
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
        guess = buckling_guess(L, compression, 201)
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

        def slide(q0: np.ndarray, i: int, by: float) -> None:
            data.qpos[:] = q0
            data.qpos[i] += by  # slide joints: qpos and dof indices agree

        return _linearised(model, data, ys, slide)

    def frequencies(self, n: int, end: str, law: str, modes: int = 2) -> np.ndarray:
        return _eigenfrequencies(*self.linear_system(n, end, law))[:modes]

    def simulated_frequencies(
        self, n: int, end: str, law: str, periods: float = 10.0, modes: int = 2
    ) -> tuple[np.ndarray, dict]:
        """Frequencies (rad/s) fitted to the simulated tip history, damping off: ``Euler`` (the
        rod's forces explicit, no numerical damping) at 0.5 / omega_max, released from the
        linear static deflection of a small tip load."""
        w_max = float(_eigenfrequencies(*self.linear_system(n, end, law))[-1])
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
        return _ring_down(model, data, lambda: data.xpos[tip, 1], dt, w_ref, periods, modes)


def _run_to_rest(model, data, tau, max_tau, tol, before_step, dofs) -> tuple[int, float]:
    """Step in chunks of 20 until max |qvel[dofs]| tau < `tol` or `max_tau` time constants
    have passed; `before_step()` runs before every step. Returns (steps, that residual)."""
    steps, chunk = 0, 20
    limit = int(max_tau * tau / model.opt.timestep)
    residual = math.inf
    while steps < limit:
        for _ in range(chunk):
            before_step()
            mujoco.mj_step(model, data)
        steps += chunk
        residual = float(np.abs(data.qvel[dofs]).max()) * tau
        if residual < tol:
            break
    return steps, residual


def _linearised(model, data, dofs: np.ndarray, displace) -> tuple[np.ndarray, np.ndarray]:
    """(K, M) on `dofs` at the current state: MuJoCo's mass matrix and the central difference
    of the passive force; `displace(q0, i, by)` sets the state moved by `by` along dof i."""
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    q0 = data.qpos.copy()
    K = np.zeros((dofs.size, dofs.size))
    eps = 1e-7
    for col, i in enumerate(dofs):
        f = []
        for sgn in (1.0, -1.0):
            displace(q0, i, sgn * eps)
            mujoco.mj_forward(model, data)
            f.append(data.qfrc_passive[dofs].copy())
        K[:, col] = -(f[0] - f[1]) / (2 * eps)
    return 0.5 * (K + K.T), full[np.ix_(dofs, dofs)]


def _eigenfrequencies(K: np.ndarray, M: np.ndarray) -> np.ndarray:
    """All natural frequencies (rad/s) of K x = omega^2 M x, lowest first."""
    return np.sqrt(eigh(K, M, eigvals_only=True))


def _ring_down(model, data, tip_y, dt, w_ref, periods, modes) -> tuple[np.ndarray, dict]:
    """Step the released model, sample `tip_y()` about 1200 times per period 2 pi / `w_ref`
    for `periods` periods and fit the lowest `modes` frequencies (one more fitted, dropped)."""
    period = 2 * math.pi / w_ref
    stride = max(1, int(period / (1200 * dt)))
    samples = int(periods * period / (dt * stride))
    y = np.empty(samples)
    for i in range(samples):
        mujoco.mj_step(model, data, nstep=stride)
        y[i] = tip_y()
    t = dt * stride * np.arange(1, samples + 1)
    w = fit_frequencies(t, y, modes + 1)
    return w[:modes], {"timestep": dt, "samples": samples, "simulated_s": float(t[-1])}
