"""Record selection and formatting shared by the validation report's tables and figures."""

from __future__ import annotations

import math


def _pct(x: float | None) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return ""
    if math.isinf(x):
        return "failed"
    return f"{100 * x:.3g} %"


def _method(r: dict) -> str:
    return r.get("method") or ""


def _is_main(r: dict) -> bool:
    """The case 1-4 sweep of the validated models (not the MuJoCo extras)."""
    m = _method(r)
    return r.get("sweep", True) and "armature" not in m


def _rows(records: list[dict], case: str, **match) -> list[dict]:
    out = [r for r in records if r["case"] == case]
    for k, v in match.items():
        out = [r for r in out if r.get(k) == v]
    return out


def _label(model: str, end: str) -> str:
    return f"{model}, {end} ends"


def _find_order(records, case, model, end) -> dict | None:
    for r in records:
        if (
            r["case"] == "6-convergence"
            and r["of_case"] == case
            and r["model"] == model
            and r["end_treatment"] == end
            and r["bending_law"] == "continuum"
            and "armature" not in (r.get("method_of") or "")
            and "simulated" not in (r.get("method_of") or "")
        ):
            return r
    return None
