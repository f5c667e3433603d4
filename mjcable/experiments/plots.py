"""Figures: one run's shapes and error (Figs. 6/8/9), batch box plots and shape grids (Figs. 7/10).

Matplotlib with the Agg backend: works headless, writes PNG.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLORS = {"initial": "tab:red", "desired": "tab:green", "profile": "tab:cyan", "final": "black"}
MODEL_COLORS = {"mass-spring": "tab:blue", "mujoco": "tab:orange", "mujoco-iiwa": "tab:purple"}
#: Fixed margins of the per-run figures (fractions of the figure), where tight_layout would lay
#: the figure out once more only to find them: it was about half the time of every plot.
_RUN_MARGINS = {"left": 0.13, "right": 0.97, "bottom": 0.13, "top": 0.92}


def _draw_shapes(ax, initial, desired, final=None, profiles: Sequence[np.ndarray] = (), title=""):
    for k, p in enumerate(profiles[:-1]):
        ax.plot(
            p[:, 0],
            p[:, 1],
            "-",
            color=COLORS["profile"],
            lw=0.8,
            alpha=0.6,
            label="intermediate profiles" if k == 0 else None,
        )
    ax.plot(initial[:, 0], initial[:, 1], "o-", color=COLORS["initial"], ms=3, label="initial")
    ax.plot(desired[:, 0], desired[:, 1], "s-", color=COLORS["desired"], ms=4, label="desired")
    if final is not None:
        ax.plot(final[:, 0], final[:, 1], "x--", color=COLORS["final"], ms=5, label="final")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, lw=0.3)
    ax.set_title(title, fontsize=9, y=1.0)  # a fixed y: no search for ticks above the axes


def plot_run_shapes(path: Path, task, profiles, final, title: str | None = None) -> None:
    fig, ax = plt.subplots(figsize=(6, 4.5))
    _draw_shapes(ax, task.initial, task.desired, final, profiles, title or task.name)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=8, loc="best")
    fig.subplots_adjust(**_RUN_MARGINS)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_run_error(path: Path, log: dict[str, np.ndarray], title: str) -> None:
    fig, ax = plt.subplots(figsize=(6, 3.5))
    t = log["t"]
    if t.size:
        ax.semilogy(t, np.maximum(log["e_mean"], 1e-7) * 1e3, label="e_mean to desired")
        ax.semilogy(t, np.maximum(log["e_max"], 1e-7) * 1e3, label="e_max (Euclidean) to desired")
        ax.semilogy(
            t,
            np.maximum(log["e_profile"], 1e-7) * 1e3,
            lw=0.8,
            alpha=0.7,
            label="e_mean to current profile",
        )
        changes = np.flatnonzero(np.diff(log["stage"])) + 1
        for i in changes:
            ax.axvline(t[i], color="0.8", lw=0.5)
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("error (mm)")
    ax.set_title(title, fontsize=9, y=1.0)
    ax.grid(True, which="both", lw=0.3)
    # A fixed corner: "best" would test every one of the thousands of points.
    ax.legend(fontsize=8, loc="lower left")
    fig.subplots_adjust(**_RUN_MARGINS)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_boxes(path: Path, groups: dict[str, dict[str, list[float]]], title: str) -> None:
    """Box plots of per-point errors (mm): groups[label][series] = errors; one box per series
    within each label (e.g. label = TC, series = setup or model)."""
    labels = list(groups)
    series = sorted({s for g in groups.values() for s in g})
    fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(labels) * max(1, len(series)) / 1.5), 4))
    width = 0.8 / max(1, len(series))
    cmap = plt.get_cmap("tab10")
    for j, name in enumerate(series):
        data = [groups[label].get(name, []) for label in labels]
        pos = np.arange(len(labels)) + (j - (len(series) - 1) / 2) * width
        keep = [i for i, d in enumerate(data) if len(d)]
        if not keep:
            continue
        bp = ax.boxplot(
            [data[i] for i in keep],
            positions=pos[keep],
            widths=width * 0.9,
            patch_artist=True,
            showfliers=True,
        )
        color = MODEL_COLORS.get(name, cmap(j))
        for box in bp["boxes"]:
            box.set_facecolor(color)
            box.set_alpha(0.6)
        ax.plot([], [], "s", color=color, label=name)
    ax.set_xticks(np.arange(len(labels)))
    ax.set_xticklabels(labels, fontsize=8)
    ax.set_yscale("symlog", linthresh=0.1)
    ax.set_ylabel("point error (mm)")
    ax.set_title(title, fontsize=10, y=1.0)
    ax.grid(True, axis="y", lw=0.3)
    ax.legend(fontsize=8)
    _fixed_margins(fig, left=0.85, right=0.15, bottom=0.45, top=0.35)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_shape_grid(path: Path, panels: list[dict[str, Any]], title: str, cols: int = 3) -> None:
    """panels: dicts with initial, desired, profiles, finals ({label: (N, 2)}), title."""
    rows = max(1, int(np.ceil(len(panels) / cols)))
    fig, axs = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.3 * rows), squeeze=False)
    cmap = plt.get_cmap("tab10")
    for ax, panel in zip(axs.ravel(), panels, strict=False):
        _draw_shapes(
            ax, panel["initial"], panel["desired"], None, panel.get("profiles", ()), panel["title"]
        )
        for j, (label, shape) in enumerate(panel.get("finals", {}).items()):
            model, _, planner = label.partition(" ")
            color = MODEL_COLORS.get(model, cmap(j + 3))
            style = "+:" if planner == "paper" else "x--"  # the model's colour, the planner's line
            ax.plot(shape[:, 0], shape[:, 1], style, ms=4, lw=1.0, color=color, label=label)
    for ax in axs.ravel()[len(panels) :]:
        ax.axis("off")
    handles, labels = axs.ravel()[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(6, len(labels)), fontsize=8)
    fig.suptitle(title)
    # Room below for the shared legend; between the panels for their tick labels and titles.
    _fixed_margins(fig, left=0.6, right=0.15, bottom=0.75, top=0.5, wspace=0.22, hspace=0.35)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _fixed_margins(fig, left: float, right: float, bottom: float, top: float, **spacing) -> None:
    """Margins in inches, whatever the figure's size: tight_layout would find about the same
    ones by drawing the whole figure once more, most of the time of a plot."""
    width, height = fig.get_size_inches()
    fig.subplots_adjust(
        left=left / width,
        right=1.0 - right / width,
        bottom=bottom / height,
        top=1.0 - top / height,
        **spacing,
    )
