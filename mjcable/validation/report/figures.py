"""The validation report's figures (matplotlib, Agg backend), one per case."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mjcable.validation import cases as C  # noqa: E402
from mjcable.validation import references as ref  # noqa: E402
from mjcable.validation.report.common import _find_order, _is_main, _label, _rows  # noqa: E402

_STYLE = {
    ("mass-spring", "corrected"): dict(color="tab:blue", ls="-", marker="o"),
    ("mass-spring", "paper"): dict(color="tab:blue", ls="--", marker="s", mfc="none"),
    ("mujoco", "corrected"): dict(color="tab:orange", ls="-", marker="o"),
    ("mujoco", "paper"): dict(color="tab:orange", ls="--", marker="s", mfc="none"),
    ("mujoco-flex", "corrected"): dict(color="tab:green", ls="-", marker="^"),
    ("mujoco-flex", "paper"): dict(color="tab:green", ls="--", marker="v", mfc="none"),
}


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
    """Write each case's figure that has records; case -> file name."""
    out: dict[str, str] = {}
    for case, name, make in _FIGURES:
        fig = make(records)
        if fig is not None:
            fig.tight_layout()
            fig.savefig(out_dir / name, dpi=110)
            plt.close(fig)
            out[case] = name
    return out


def _case1(records: list[dict]):
    fig, ax = plt.subplots(figsize=(6, 4.2))
    _convergence_axes(ax, records, "1-cantilever-small-load", "case 1: |tip / (PL^3/3EI) - 1|")
    return fig


def _case2(records: list[dict]):
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    s = np.linspace(0, 1, 400)
    _shape_axes(axes[0], records, "2-cantilever-large-load", ref.cantilever_elastica(-3.0).shape(s))
    _convergence_axes(axes[1], records, "2-cantilever-large-load", "case 2: tip error / L")
    _convergence_axes(axes[2], records, "2-cantilever-large-load-shape", "case 2: shape error / L")
    return fig


def _case3(records: list[dict]):
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    s = np.linspace(0, 1, 400)
    _shape_axes(axes[0], records, "3-buckling", ref.buckled_elastica(C.COMPRESSION).shape(s))
    _convergence_axes(axes[1], records, "3-buckling", "case 3: shape error / L")
    return fig


def _case4(records: list[dict]):
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    _convergence_axes(axes[0], records, "4-frequency-1", "case 4: |omega_1 / omega_1,EB - 1|")
    _convergence_axes(axes[1], records, "4-frequency-2", "case 4: |omega_2 / omega_2,EB - 1|")
    return fig


def _case5(records: list[dict]):
    """Largest strain per task and plant."""
    st = _rows(records, "5-stretch")
    if not st:
        return None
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
    return fig


def _case6(records: list[dict]):
    """The fitted orders."""
    orders = _rows(records, "6-convergence")
    if not orders:
        return None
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
    return fig


def _case7(records: list[dict]):
    """Both bending laws side by side."""
    law = _rows(records, "7-bending-law")
    if not law:
        return None
    keys = sorted({r["of_case"] for r in law})
    fig, ax = plt.subplots(figsize=(9, 4))
    width = 0.2
    combos = [(m, lw) for m in ("mass-spring", "mujoco") for lw in ("continuum", "paper")]
    for k, (m, lw) in enumerate(combos):
        vals = []
        for key in keys:
            rr = [
                r for r in law if r["model"] == m and r["bending_law"] == lw and r["of_case"] == key
            ]
            vals.append(max(rr[0]["error"], 1e-8) if rr else np.nan)
        ax.bar(np.arange(len(keys)) + (k - 1.5) * width, vals, width, label=f"{m}, {lw} law")
    ax.set_yscale("log")
    ax.set_xticks(np.arange(len(keys)), keys, fontsize=7)
    ax.set_ylabel("error at N = 20 (corrected ends)")
    ax.set_ylim(top=20.0)
    ax.legend(fontsize=7, ncol=2, loc="upper center")
    ax.set_title("case 7: k = E I / l (continuum) vs k = 3 E I / l (paper)", fontsize=9)
    return fig


def _case8(records: list[dict]):
    """Shapes held at the desired poses, per task."""
    cross = _rows(records, "8-cross-model", end_treatment="paper")
    if not cross:
        return None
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
        "(orange x), paper ends on both; title: largest difference",
        fontsize=8,
    )
    return fig


_FIGURES = (
    ("1", "case1_cantilever_small.png", _case1),
    ("2", "case2_cantilever_large.png", _case2),
    ("3", "case3_buckling.png", _case3),
    ("4", "case4_frequencies.png", _case4),
    ("5", "case5_stretch.png", _case5),
    ("6", "case6_orders.png", _case6),
    ("7", "case7_bending_law.png", _case7),
    ("8", "case8_cross_model.png", _case8),
)
