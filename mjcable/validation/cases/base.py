"""The validation's cable, loads, resolutions and bounds, and the record every case returns."""

from __future__ import annotations

from typing import Any

from mjcable.core.task import Cable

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
