"""Cases 1-4 (cantilevers under a small and a large tip load, clamped-clamped buckling, free
vibration), case 6 (their convergence orders) and case 7 (the bending law)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mjcable.validation import references as ref
from mjcable.validation.cases.base import (
    CHECK_N,
    COMPRESSION,
    LARGE_LOAD,
    MIN_ORDER,
    SMALL_LOAD,
    TOLERANCES,
    record,
)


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
