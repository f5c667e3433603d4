"""Figures: one run's shapes and error (Figs. 6/8/9), batch box plots and shape grids (Figs. 7/10).

Matplotlib with the Agg backend: works headless, writes PNG.
"""

from __future__ import annotations

import threading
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


class _RunFigure:
    """One per-run figure, built once per process and redrawn for every run: the axes, their
    ticks and the text layout are made once (most of the time of a fresh figure), each run only
    replaces the lines' data, the limits, the title and the legend. Not pyplot's: nothing else
    can close it."""

    def __init__(self, size: tuple[float, float]):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.fig = Figure(figsize=size)
        FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_subplot()
        self.fig.subplots_adjust(**_RUN_MARGINS)
        self.lines: dict[str, Any] = {}

    def line(self, name: str, *fmt: str, **style: Any):
        self.lines[name] = self.ax.plot([], [], *fmt, **style)[0]

    def show(self, name: str, x: np.ndarray, y: np.ndarray, visible: bool = True) -> None:
        line = self.lines[name]
        line.set_data(x, y)
        line.set_visible(visible)

    def save(self, path, title: str, legend_loc: str) -> None:
        ax = self.ax
        ax.set_title(title, fontsize=9, y=1.0)  # a fixed y: no search for ticks above the axes
        ax.relim(visible_only=True)
        ax.autoscale_view()
        shown = [line for line in self.lines.values() if line.get_visible() and line.get_label()]
        shown = [line for line in shown if not line.get_label().startswith("_")]
        if shown:
            ax.legend(handles=shown, fontsize=8, loc=legend_loc)
        elif ax.get_legend() is not None:
            ax.get_legend().remove()
        # zlib level 1: a tenth of the figure's time saved for 8 % more bytes than level 6
        self.fig.savefig(path, dpi=110, pil_kwargs={"compress_level": 1})


_RUN_FIGURES: dict[str, _RunFigure] = {}
_RUN_LOCK = threading.Lock()  # one figure per process: one run drawn at a time


def _joined(curves: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The curves (each (n, 2)) as one line's x and y, NaN between them (one artist)."""
    if not len(curves):
        return np.empty(0), np.empty(0)
    gap = np.full((1, 2), np.nan)
    parts = []
    for c in curves:
        parts += [np.asarray(c, float)[:, :2], gap]
    xy = np.concatenate(parts[:-1])
    return xy[:, 0], xy[:, 1]


def _shapes_figure() -> _RunFigure:
    f = _RUN_FIGURES.get("shapes")
    if f is None:
        f = _RUN_FIGURES["shapes"] = _RunFigure((6, 4.5))
        f.line(
            "profiles",
            "-",
            color=COLORS["profile"],
            lw=0.8,
            alpha=0.6,
            label="intermediate profiles",
        )
        f.line("initial", "o-", color=COLORS["initial"], ms=3, label="initial")
        f.line("desired", "s-", color=COLORS["desired"], ms=4, label="desired")
        f.line("final", "x--", color=COLORS["final"], ms=5, label="final")
        f.ax.set_aspect("equal", adjustable="datalim")
        f.ax.grid(True, lw=0.3)
        f.ax.set_xlabel("x (m)")
        f.ax.set_ylabel("y (m)")
    return f


def plot_run_shapes(path: Path, task, profiles, final, title: str | None = None) -> None:
    """Initial, desired and final shape with the intermediate profiles (Figs. 6/9)."""
    with _RUN_LOCK:
        f = _shapes_figure()
        between = list(profiles[:-1])
        f.show("profiles", *_joined(between), visible=bool(between))
        f.show("initial", *_joined([task.initial]))
        f.show("desired", *_joined([task.desired]))
        if final is None:
            f.show("final", np.empty(0), np.empty(0), visible=False)
        else:
            f.show("final", *_joined([final]))
        f.save(path, title or task.name, "best")


def _error_figure() -> _RunFigure:
    f = _RUN_FIGURES.get("error")
    if f is None:
        f = _RUN_FIGURES["error"] = _RunFigure((6, 3.5))
        ax = f.ax
        ax.set_yscale("log")
        f.line("e_mean", label="e_mean to desired")
        f.line("e_max", label="e_max (Euclidean) to desired")
        f.line("e_profile", lw=0.8, alpha=0.7, label="e_mean to current profile")
        # the stage changes: vertical lines as one artist, x in data, y across the axes
        f.lines["_stages"] = ax.plot(
            [], [], color="0.8", lw=0.5, transform=ax.get_xaxis_transform(), label="_stages"
        )[0]
        ax.set_xlabel("simulated time (s)")
        ax.set_ylabel("error (mm)")
        ax.grid(True, which="both", lw=0.3)
    return f


def plot_run_error(path: Path, log: dict[str, np.ndarray], title: str) -> None:
    """The errors over simulated time (Fig. 8), the stage changes marked."""
    with _RUN_LOCK:
        f = _error_figure()
        t = np.asarray(log["t"], float)
        shown = bool(t.size)
        for name in ("e_mean", "e_max", "e_profile"):
            f.show(name, t, np.maximum(log[name], 1e-7) * 1e3, visible=shown)
        x = np.empty(0)
        if shown:
            changes = t[np.flatnonzero(np.diff(log["stage"])) + 1]
            x = np.repeat(changes, 3)
            x[2::3] = np.nan
        y = np.tile([0.0, 1.0, np.nan], x.size // 3)
        f.show("_stages", x, y, visible=bool(x.size))
        # A fixed corner: "best" would test every one of the thousands of points.
        f.save(path, title, "lower left")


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
