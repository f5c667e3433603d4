"""The validation report: ``validation.json`` (the records), ``validation.md`` and one figure per
case (matplotlib, Agg backend)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mjcable.validation import cases as C  # noqa: E402
from mjcable.validation import references as ref  # noqa: E402

#: Array-valued fields kept for the figures only (not written to validation.json).
_BULKY = ("points", "shapes", "desired")

_STYLE = {
    ("mass-spring", "corrected"): dict(color="tab:blue", ls="-", marker="o"),
    ("mass-spring", "paper"): dict(color="tab:blue", ls="--", marker="s", mfc="none"),
    ("mujoco", "corrected"): dict(color="tab:orange", ls="-", marker="o"),
    ("mujoco", "paper"): dict(color="tab:orange", ls="--", marker="s", mfc="none"),
    ("mujoco-flex", "corrected"): dict(color="tab:green", ls="-", marker="^"),
    ("mujoco-flex", "paper"): dict(color="tab:green", ls="--", marker="v", mfc="none"),
}

_SWEPT = (
    "1-cantilever-small-load",
    "2-cantilever-large-load",
    "2-cantilever-large-load-shape",
    "3-buckling",
    "4-frequency-1",
    "4-frequency-2",
)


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


# ---------------------------------------------------------------------------------------------


def summary_table(records: list[dict], resolutions: list[int]) -> str:
    """Markdown: case x model x end treatment, one column per N, the fitted order and the
    done-when bound and verdict at N = 20."""
    head = (
        "| Case | Model | Ends | "
        + " | ".join(f"N={n}" for n in resolutions)
        + " | Order | Bound at N=20 | Pass |\n"
        + "|---|---|---|"
        + "---:|" * len(resolutions)
        + "---:|---:|:---:|\n"
    )
    lines = []
    for case in _SWEPT:
        for model in ("mass-spring", "mujoco", "mujoco-flex"):
            for end in ("paper", "corrected"):
                rs = [
                    r
                    for r in _rows(records, case, model=model, end_treatment=end)
                    if r["bending_law"] == "continuum" and _is_main(r)
                ]
                if not rs:
                    continue
                by_n = {r["n"]: r for r in rs}
                cells = [_pct(by_n[n]["error"]) if n in by_n else "" for n in resolutions]
                o = _find_order(records, case, model, end)
                checked = by_n.get(C.CHECK_N)
                bound = _pct(checked["tolerance"]) if checked and checked["tolerance"] else ""
                verdicts = [r["passed"] for r in rs if r["passed"] is not None]
                if o is not None and o["passed"] is not None:
                    verdicts.append(o["passed"])
                    bound += f"{'; ' if bound else ''}order >= {C.MIN_ORDER}"
                verdict = "" if not verdicts else ("yes" if all(verdicts) else "**NO**")
                order = f"{o['error']:.2f}" if o is not None else ""
                unit = " (of L)" if rs[0]["unit"] == "of L" else ""
                lines.append(
                    f"| {case}{unit} | {model} | {end} | "
                    + " | ".join(cells)
                    + f" | {order} | {bound} | {verdict} |"
                )
    return head + "\n".join(lines) + "\n"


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


def extras_table(records: list[dict]) -> str:
    rows = [
        r
        for r in records
        if r["case"].startswith("4-frequency") and r["model"] == "mujoco" and not _is_main(r)
    ]
    if not rows:
        return ""
    lines = [
        "| Case | Ends | Method | N | Error | Bound | Pass |",
        "|---|---|---|---:|---:|---:|:---:|",
    ]
    for r in sorted(rows, key=lambda r: (r["case"], _method(r), r["end_treatment"], r["n"])):
        verdict = "" if r["passed"] is None else ("yes" if r["passed"] else "**NO**")
        lines.append(
            f"| {r['case']} | {r['end_treatment']} | {_method(r)} | {r['n']} | "
            f"{_pct(r['value'])} | {_pct(r['tolerance'])} | {verdict} |"
        )
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# Figures


def _convergence_axes(ax, records, case, title):
    for (model, end), style in _STYLE.items():
        rs = sorted(
            [
                r
                for r in _rows(records, case, model=model, end_treatment=end)
                if r["bending_law"] == "continuum" and _is_main(r)
            ],
            key=lambda r: r["n"],
        )
        if not rs:
            continue
        h = [r["spacing"] for r in rs]
        e = [max(r["error"], 1e-12) for r in rs]
        o = _find_order(records, case, model, end)
        lab = _label(model, end) + (f" (order {o['error']:.2f})" if o else "")
        ax.loglog(h, e, label=lab, **style)
    tol = C.TOLERANCES.get(case)
    if tol:
        ax.axhline(tol, color="k", lw=0.8, ls=":", label="bound at N = 20")
    ax.set_xlabel("spacing l (m)")
    ax.set_ylabel("error")
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7)


def _shape_axes(ax, records, case, reference: np.ndarray, n: int = C.CHECK_N):
    ax.plot(reference[:, 0], reference[:, 1], "k-", lw=2.5, alpha=0.35, label="elastica")
    for (model, end), style in _STYLE.items():
        rs = [
            r
            for r in _rows(records, case, model=model, end_treatment=end, n=n)
            if r["bending_law"] == "continuum" and "points" in r
        ]
        if rs:
            p = np.asarray(rs[0]["points"])
            ax.plot(p[:, 0], p[:, 1], ms=3, lw=1, label=_label(model, end), **style)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x / L")
    ax.set_ylabel("y / L")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"shapes at N = {n}", fontsize=9)


def figures(out_dir: Path, records: list[dict], meta: dict) -> dict[str, str]:
    out: dict[str, str] = {}

    def save(fig, name):
        fig.tight_layout()
        fig.savefig(out_dir / name, dpi=110)
        plt.close(fig)
        return name

    fig, ax = plt.subplots(figsize=(6, 4.2))
    _convergence_axes(ax, records, "1-cantilever-small-load", "case 1: |tip / (PL^3/3EI) - 1|")
    out["1"] = save(fig, "case1_cantilever_small.png")

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    s = np.linspace(0, 1, 400)
    _shape_axes(axes[0], records, "2-cantilever-large-load", ref.cantilever_elastica(-3.0).shape(s))
    _convergence_axes(axes[1], records, "2-cantilever-large-load", "case 2: tip error / L")
    _convergence_axes(axes[2], records, "2-cantilever-large-load-shape", "case 2: shape error / L")
    out["2"] = save(fig, "case2_cantilever_large.png")

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    _shape_axes(axes[0], records, "3-buckling", ref.buckled_elastica(C.COMPRESSION).shape(s))
    _convergence_axes(axes[1], records, "3-buckling", "case 3: shape error / L")
    out["3"] = save(fig, "case3_buckling.png")

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    _convergence_axes(axes[0], records, "4-frequency-1", "case 4: |omega_1 / omega_1,EB - 1|")
    _convergence_axes(axes[1], records, "4-frequency-2", "case 4: |omega_2 / omega_2,EB - 1|")
    out["4"] = save(fig, "case4_frequencies.png")

    st = _rows(records, "5-stretch")
    if st:
        tasks = sorted({r["task"] for r in st})
        fig, ax = plt.subplots(figsize=(max(6, 0.55 * len(tasks) + 2), 4))
        x = np.arange(len(tasks))
        for k, model in enumerate(("mass-spring", "mujoco")):
            vals = []
            for t in tasks:
                rr = [r for r in st if r["task"] == t and r["model"] == model]
                vals.append(min(rr[0]["error"], 1.0) if rr else np.nan)
            ax.bar(x + (k - 0.5) * 0.4, vals, 0.4, label=model)
        ax.axhline(C.MAX_STRAIN, color="k", ls=":", lw=1, label="0.1 %")
        ax.set_yscale("log")
        ax.set_xticks(x, tasks, rotation=60, ha="right", fontsize=7)
        ax.set_ylabel("largest strain")
        ax.legend(fontsize=7)
        ax.set_title("case 5: largest strain replaying each task's path", fontsize=9)
        out["5"] = save(fig, "case5_stretch.png")

    orders = _rows(records, "6-convergence")
    if orders:
        main = [
            r
            for r in orders
            if r["bending_law"] == "continuum" and "armature" not in (r.get("method_of") or "")
        ]
        labels = [f"{r['of_case']}\n{r['model']}, {r['end_treatment']}" for r in main]
        fig, ax = plt.subplots(figsize=(max(7, 0.45 * len(main) + 2), 4.5))
        colours = [_STYLE[(r["model"], r["end_treatment"])]["color"] for r in main]
        hatch = ["" if r["end_treatment"] == "corrected" else "//" for r in main]
        bars = ax.bar(np.arange(len(main)), [r["error"] for r in main], color=colours)
        for b, hh in zip(bars, hatch, strict=True):
            b.set_hatch(hh)
        ax.axhline(C.MIN_ORDER, color="k", ls=":", lw=1, label=f"order {C.MIN_ORDER}")
        ax.set_xticks(np.arange(len(main)), labels, rotation=75, ha="right", fontsize=6)
        ax.set_ylabel("fitted order")
        ax.legend(fontsize=7)
        ax.set_title("case 6: convergence orders (hatched: paper ends)", fontsize=9)
        out["6"] = save(fig, "case6_orders.png")

    law = _rows(records, "7-bending-law")
    if law:
        keys = sorted({r["of_case"] for r in law})
        fig, ax = plt.subplots(figsize=(9, 4))
        width = 0.2
        combos = [(m, lw) for m in ("mass-spring", "mujoco") for lw in ("continuum", "paper")]
        for k, (m, lw) in enumerate(combos):
            vals = []
            for key in keys:
                rr = [
                    r
                    for r in law
                    if r["model"] == m and r["bending_law"] == lw and r["of_case"] == key
                ]
                vals.append(max(rr[0]["error"], 1e-8) if rr else np.nan)
            ax.bar(np.arange(len(keys)) + (k - 1.5) * width, vals, width, label=f"{m}, {lw} law")
        ax.set_yscale("log")
        ax.set_xticks(np.arange(len(keys)), keys, fontsize=7)
        ax.set_ylabel("error at N = 20 (corrected ends)")
        ax.set_ylim(top=20.0)
        ax.legend(fontsize=7, ncol=2, loc="upper center")
        ax.set_title("case 7: k = E I / l (continuum) vs k = 3 E I / l (paper)", fontsize=9)
        out["7"] = save(fig, "case7_bending_law.png")

    cross = _rows(records, "8-cross-model", end_treatment="paper")
    if cross:
        cols = 6
        rows = math.ceil(len(cross) / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 2.3 * rows), squeeze=False)
        for ax, r in zip(axes.flat, cross, strict=False):
            d = np.asarray(r["desired"])
            ax.plot(d[:, 0], d[:, 1], "-", color="tab:green", lw=3, alpha=0.35)
            for m, st_ in (("mass-spring", "o-"), ("mujoco", "x--")):
                p = np.asarray(r["shapes"][m])
                ax.plot(p[:, 0], p[:, 1], st_, ms=2.5, lw=0.8, color=_STYLE[(m, "paper")]["color"])
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_title(f"{r['task']}: {1e3 * r['error']:.1f} mm", fontsize=7)
            ax.tick_params(labelsize=5)
        for ax in list(axes.flat)[len(cross) :]:
            ax.axis("off")
        fig.suptitle(
            "case 8: held at the desired poses (green), mass-spring (blue o) vs MuJoCo "
            "(orange x), the plants' default paper ends; title: largest difference",
            fontsize=8,
        )
        out["8"] = save(fig, "case8_cross_model.png")
    return out


# ---------------------------------------------------------------------------------------------


def markdown(records: list[dict], meta: dict, figs: dict[str, str]) -> str:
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
        md.append("| Task | mass-spring | MuJoCo |\n|---|---:|---:|")
        for t in sorted({r["task"] for r in st}):
            cells = []
            for m in ("mass-spring", "mujoco"):
                rr = [r for r in st if r["task"] == t and r["model"] == m]
                cells.append(
                    ""
                    if not rr
                    else (_pct(rr[0]["error"]) + ("" if rr[0]["passed"] else " **NO**"))
                )
            md.append(f"| {t} | {cells[0]} | {cells[1]} |")
        md.append(f"\n![case 5]({figs.get('5', '')})\n")

    md.append("\n## 6. Convergence\n")
    md.append(
        "The orders in the summary table. The corrected ends must converge at order >= "
        f"{C.MIN_ORDER}; the paper's discretisation converges at first order (its clamp "
        "holds a whole first segment rigid, which shifts the clamp by O(l)).\n"
    )
    md.append(f"![case 6]({figs.get('6', '')})\n")

    md.append("\n## 7. The bending law\n")
    law = _rows(records, "7-bending-law")
    verdict = meta.get("law_verdict", {})
    if law:
        keys = sorted({r["of_case"] for r in law})
        md.append("| Model | Law | " + " | ".join(keys) + " |")
        md.append("|---|---|" + "---:|" * len(keys))
        for m in ("mass-spring", "mujoco"):
            for lw in ("continuum", "paper"):
                cells = []
                for key in keys:
                    rr = [
                        r
                        for r in law
                        if r["model"] == m and r["bending_law"] == lw and r["of_case"] == key
                    ]
                    cells.append(_pct(rr[0]["value"]) if rr else "")
                md.append(f"| {m} | {lw} | " + " | ".join(cells) + " |")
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

    md.append("\n## 8. Cross-model statics\n")
    cross = _rows(records, "8-cross-model")
    md.append(
        "Both plants start at the task's desired shape and are held at its grasp poses "
        "(4 s, then 1 s more to check they settled); the MuJoCo chain (20 capsules) is measured "
        "at the task's 10 points by arc length. Columns: the largest point distance between "
        "the models, with the plants' default paper ends and with corrected ends on both; then "
        "how far each settles from the continuum rod held at the same poses (the mass-spring "
        "model with corrected ends at 81 points, resampled to the task's points; ~0.05 mm "
        "from the elastica by case 3). The desired shapes are equilibria of the 10-point "
        "paper model, so the mass-spring plant stays on them.\n"
    )
    if cross:
        md.append(
            "| Task | diff, paper ends | diff, corrected ends | from rod: mass-spring, paper | "
            "MuJoCo, paper | mass-spring, corrected | MuJoCo, corrected |\n"
            "|---|---:|---:|---:|---:|---:|---:|"
        )

        def mm(x):
            return "" if x is None else f"{1e3 * x:.2f} mm"

        for t in sorted({r["task"] for r in cross}):
            cells = []
            by_end = {}
            for end in ("paper", "corrected"):
                rr = [r for r in cross if r["task"] == t and r["end_treatment"] == end]
                by_end[end] = rr[0] if rr else None
                cells.append(mm(rr[0]["error"]) if rr else "")
            for end in ("paper", "corrected"):
                r = by_end[end]
                for m in ("mass-spring", "mujoco"):
                    cells.append("" if r is None else mm(r["from_rod_m"][m]))
            md.append(f"| {t} | " + " | ".join(cells) + " |")
        paper = [r for r in cross if r["end_treatment"] == "paper"]
        if paper:
            worst = max(paper, key=lambda r: r["error"])
            md.append(
                f"\nLargest difference with the default ends: {1e3 * worst['error']:.2f} mm "
                f"({_pct(worst['relative_to_length'])} of L) on {worst['task']}.\n"
            )
    md.append(f"![case 8]({figs.get('8', '')})\n")

    md.append("\n## Timing\n")
    md.append("| Part | s |\n|---|---:|")
    for k, v in meta["timing_s"].items():
        md.append(f"| {k} | {v:.1f} |")
    md.append("")
    return "\n".join(md) + "\n"


def _lean(r: dict) -> dict:
    return {k: v for k, v in r.items() if k not in _BULKY}


def write_report(out_dir: Path, records: list[dict], meta: dict) -> list[Path]:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figs = figures(out_dir, records, meta)
    json_path = out_dir / "validation.json"

    def clean(x: Any) -> Any:
        if isinstance(x, float) and not math.isfinite(x):
            return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if isinstance(x, np.generic):
            return x.item()
        return x

    json_path.write_text(json.dumps([clean(_lean(r)) for r in records], indent=1) + "\n")
    (out_dir / "validation_meta.json").write_text(json.dumps(clean(meta), indent=1) + "\n")
    md_path = out_dir / "validation.md"
    md_path.write_text(markdown(records, meta, figs))
    return [md_path, json_path]
