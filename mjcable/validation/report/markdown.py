"""The validation report's text, ``validation.md``: one section per case around the tables
(:mod:`~mjcable.validation.report.tables`) and the figures."""

from __future__ import annotations

import math

from mjcable.validation import cases as C
from mjcable.validation import references as ref
from mjcable.validation.report.common import _pct, _rows
from mjcable.validation.report.tables import (
    cross_table,
    extras_table,
    law_table,
    stretch_table,
    summary_table,
)


def markdown(records: list[dict], meta: dict, figs: dict[str, str]) -> str:
    md: list[str] = []
    md.extend(_overview(records, meta))
    md.extend(_beam_sections(figs))
    md.extend(_stretch_section(records, figs))
    md.extend(_convergence_section(figs))
    md.extend(_law_section(records, meta, figs))
    md.extend(_cross_section(records, figs))
    md.extend(_timing_section(meta))
    return "\n".join(md) + "\n"


def _overview(records: list[dict], meta: dict) -> list[str]:
    """Title, verdict, the cable, the summary table and the failed checks."""
    res = meta["resolutions"]
    cab = meta["cable"]
    judged = [r for r in records if r["passed"] is not None]
    failed = [r for r in judged if not r["passed"]]
    md = []
    md.append("# Physics validation of the cable models\n")
    md.append(
        f"{len(judged) - len(failed)} of {len(judged)} checks passed"
        + (f" (**{len(failed)} failed**)" if failed else "")
        + f"; {len(records) - len(judged)} further records are reported, not judged. "
        f"Run time {meta['timing_s']['total']:.0f} s"
        + (" (quick run)" if meta["quick"] else "")
        + ".\n"
    )
    md.append(
        f"Cable: L = {cab['length']} m, d = {1e3 * cab['diameter']:.0f} mm, "
        f"E = {cab['youngs_modulus']:.3g} Pa, EI = {cab['bending_rigidity']:.4g} N m^2, "
        f"rho = {cab['linear_density']} kg/m (the paper's). N is the mass-spring model's number "
        "of points (spacing L / (N - 1)) and the MuJoCo chain's number of capsules (joint "
        "spacing L / N with paper ends, L / (N - 1) with corrected ones). Errors are relative "
        "(cases 1, 4) or fractions of L (cases 2, 3). Continuum bending law (k = E I / l) "
        "throughout except case 7. Bounds apply at N = 20 to the corrected ends; the paper's "
        "discretisation (first segment rigid in the clamp, eqs. 6-7) is reported beside. "
        "mujoco-flex is MuJoCo's own 1-D flex rod (discrete elastic rod, edges held at length by "
        "its edge equality) with N elements, spacing L / N; its corrected clamp has a ghost "
        "vertex just behind the clamped end (`mjcable/plants/mujoco_flex.py`), its paper clamp "
        "holds the first edge rigid; cases 1-4 only.\n"
    )
    md.append("## Summary\n")
    md.append(summary_table(records, res))
    md.append(
        "\nOrders are least-squares slopes of log(error) against log(spacing) over the "
        "resolutions shown.\n"
    )
    ex = extras_table(records)
    if ex:
        md.append("\nMuJoCo frequencies measured other ways:\n\n" + ex)
    if failed:
        md.append("\n### Failed checks\n")
        for r in failed:
            md.append(
                f"- {r['case']} {r['model']} n={r['n']} {r.get('task') or r['end_treatment']}: "
                f"{r['error']:.4g} > {r['tolerance']:.4g}"
            )
        md.append("")
    return md


def _beam_sections(figs: dict[str, str]) -> list[str]:
    """Cases 1-4: cantilevers, buckling, frequencies."""
    md = []
    md.append("\n## 1. Cantilever, small tip load\n")
    md.append(
        f"P = {C.SMALL_LOAD:g} E I / L^2 at the free tip (dead load), against linear theory "
        "P L^3 / (3 E I) (the elastica differs by ~1e-7 here).\n"
    )
    md.append(f"![case 1]({figs.get('1', '')})\n")
    md.append("\n## 2. Cantilever, large tip load\n")
    sol = ref.cantilever_elastica(-C.LARGE_LOAD)
    md.append(
        f"P = {C.LARGE_LOAD:g} E I / L^2: the elastica (solve_bvp) tips by "
        f"{math.degrees(-sol.tip_angle):.1f} degrees, tip at ({sol.tip[0]:.5f}, {sol.tip[1]:.5f}) "
        "L. The judged error is the tip's distance from the elastica's; the shape error is the "
        "largest distance of a model point from the elastica at the point's arc length.\n"
    )
    md.append(f"![case 2]({figs.get('2', '')})\n")
    md.append("\n## 3. Clamped-clamped buckling\n")
    b = ref.buckled_elastica(C.COMPRESSION)
    md.append(
        f"Both ends clamped along +x, {100 * (1 - C.COMPRESSION):.0f} % of L apart. The first "
        f"buckled mode: end force {b.force[0]:.3f} E I / L^2, height {b.height:.4f} L. The MuJoCo "
        "chain's tip is welded to a static holder; its residual gap is in the records "
        "(`end_gap_m`, `end_gap_rad`). The clamped shape does not depend on a uniform stiffness "
        "factor, so both laws give the same result here (case 7).\n"
    )
    md.append(f"![case 3]({figs.get('3', '')})\n")
    md.append("\n## 4. Free vibration\n")
    md.append(
        "First two cantilever frequencies against Euler-Bernoulli, omega_n = beta_n^2 "
        "sqrt(E I / (rho L^4)), beta_1 L = 1.8751, beta_2 L = 4.6941. Both models: the "
        "generalised eigenproblem of the model linearised at the straight cantilever (the "
        "mass-spring model's exact Jacobian and lumped masses; MuJoCo's own mass matrix "
        "`mj_fullM` and the central difference of its passive joint forces), damping off. The "
        "mass-spring model's backward Euler damps every mode, so its time history would "
        "measure the integrator. The MuJoCo chain is validated with no joint armature; the "
        "plants' default armature (a numerical device) lowers the second frequency by ~2 %. "
        "The MuJoCo frequencies are also measured from a simulated, undamped tip history "
        "(table above).\n"
    )
    md.append(f"![case 4]({figs.get('4', '')})\n")
    return md


def _stretch_section(records: list[dict], figs: dict[str, str]) -> list[str]:
    md = []
    md.append("\n## 5. Stretch on every shipped task\n")
    st = _rows(records, "5-stretch")
    md.append(
        "Each plant with its default options replays the task's Algorithm 1 path (the grasp "
        "poses of each intermediate profile in turn, each leg at the planners' speed limits "
        "eta), then holds for 1 s. Mass-spring: the largest |l_i / l_s - 1| after any step; "
        "MuJoCo (rigid capsules): the weld's gap at gripper 2 over l_s after any move. Bound "
        f"{_pct(C.MAX_STRAIN)}.\n"
    )
    if st:
        md.extend(stretch_table(st))
        md.append(f"\n![case 5]({figs.get('5', '')})\n")
    return md


def _convergence_section(figs: dict[str, str]) -> list[str]:
    md = []
    md.append("\n## 6. Convergence\n")
    md.append(
        "The orders in the summary table. The corrected ends must converge at order >= "
        f"{C.MIN_ORDER}; the paper's discretisation converges at first order (its clamp "
        "holds a whole first segment rigid, which shifts the clamp by O(l)).\n"
    )
    md.append(f"![case 6]({figs.get('6', '')})\n")
    return md


def _law_section(records: list[dict], meta: dict, figs: dict[str, str]) -> list[str]:
    md = []
    md.append("\n## 7. The bending law\n")
    law = _rows(records, "7-bending-law")
    verdict = meta.get("law_verdict", {})
    if law:
        md.extend(law_table(law))
        md.append(
            "\nSigned errors at N = 20, corrected ends. The law that meets the bounds: "
            + ", ".join(f"{m}: **{v}**" for m, v in verdict.items())
            + ". The paper's k_b = 3 Y I / l_s (eq. 35) is three times the continuum E I / l_s: "
            "a tip load deflects the cable a third as much (-66.7 %) and frequencies come out "
            "sqrt(3) times too high (+73 %); clamped-clamped shapes do not depend on it. The law "
            "is explicit and settable in both models: `MassSpringCable.from_cable(cable, "
            'bending_law="continuum" | "paper")` (plant option `bending_law`) and '
            "`ChainParams(..., bending_law=...)` (plant option `bending_law`); the default is "
            '"continuum" everywhere.\n'
        )
    md.append(f"![case 7]({figs.get('7', '')})\n")
    return md


def _cross_section(records: list[dict], figs: dict[str, str]) -> list[str]:
    md = []
    md.append("\n## 8. Cross-model statics\n")
    cross = _rows(records, "8-cross-model")
    md.append(
        "Both plants start at the task's desired shape and are held at its grasp poses "
        "(4 s, then 1 s more to check they settled); the MuJoCo chain (20 capsules) is measured "
        "at the task's 10 points by arc length, on a frictionless table (statics: friction "
        "would hold it short of its equilibrium). Columns: the largest point distance between "
        "the models, with paper ends on both (the mass-spring plant's default) and with "
        "corrected ends on both (the MuJoCo plants' default); then "
        "how far each settles from the continuum rod held at the same poses (the mass-spring "
        "model with corrected ends at 81 points, resampled to the task's points; ~0.05 mm "
        "from the elastica by case 3). The desired shapes are equilibria of the 10-point "
        "paper model, so the mass-spring plant stays on them.\n"
    )
    if cross:
        md.extend(cross_table(cross))
        paper = [r for r in cross if r["end_treatment"] == "paper"]
        if paper:
            worst = max(paper, key=lambda r: r["error"])
            md.append(
                f"\nLargest difference with paper ends on both: {1e3 * worst['error']:.2f} mm "
                f"({_pct(worst['relative_to_length'])} of L) on {worst['task']}.\n"
            )
    md.append(f"![case 8]({figs.get('8', '')})\n")
    return md


def _timing_section(meta: dict) -> list[str]:
    md = []
    md.append("\n## Timing\n")
    md.append("| Part | s |\n|---|---:|")
    for k, v in meta["timing_s"].items():
        md.append(f"| {k} | {v:.1f} |")
    md.append("")
    return md
