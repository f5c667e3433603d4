"""Off-screen video: an MP4 recorder, and task-plane markers drawn into a MuJoCo scene.

:class:`VideoRecorder` writes RGB frames to an H.264 MP4 with imageio + imageio-ffmpeg.
:func:`add_markers` draws named polylines of task-plane points (the desired shape, the current
intermediate profile, ...) as visual-only spheres joined by thin capsules into a
:class:`mujoco.Renderer`'s scene, after ``update_scene`` and before ``render``. Both MuJoCo
plants use it for their ``render(width, height, markers)``.

Off-screen rendering needs an OpenGL backend chosen before mujoco is imported, e.g.
``MUJOCO_GL=egl`` (GPU or Mesa EGL) or ``MUJOCO_GL=osmesa``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from mjcable.errors import ConfigError

#: RGBA of the marker sets by name: the desired shape green, the current intermediate profile
#: cyan (the runner's names are "desired" and "profile").
MARKER_COLOURS: dict[str, tuple[float, float, float, float]] = {
    "desired": (0.1, 0.85, 0.2, 0.9),
    "profile": (0.0, 0.85, 0.95, 0.9),
    "current": (0.0, 0.85, 0.95, 0.9),
    "measured": (1.0, 0.9, 0.1, 0.9),
}
#: Colours for marker sets with other names, in turn.
OTHER_COLOURS = ((1.0, 0.3, 0.8, 0.9), (0.6, 0.4, 1.0, 0.9), (1.0, 0.55, 0.0, 0.9))


def check_video_path(path: Path, flag: str = "--video") -> Path:
    """`path` if an MP4 can be written there: a name ending in .mp4 that is not a folder, in a
    folder that exists or can be made and is writable. Raises ConfigError naming `flag`."""
    from mjcable.experiments.outputs import prepare_output_dir

    if path.suffix.lower() != ".mp4":
        raise ConfigError(f"{flag}: expected a file name ending in .mp4, got {str(path)!r}")
    if path.is_dir():
        raise ConfigError(f"{flag}: {path} is a folder, expected a file name ending in .mp4")
    prepare_output_dir(path.parent, flag)
    return path


class VideoRecorder:
    """Collects RGB frames of one size and writes them as an MP4 (H.264, yuv420p).

    ``with VideoRecorder("run.mp4", fps=30) as video: video.add(frame)``; frames are
    (height, width, 3) uint8 arrays (e.g. from ``plant.render(width, height, markers)``).
    """

    def __init__(
        self,
        path: str | Path,
        fps: float = 30,
        width: int = 640,
        height: int = 480,
        *,
        quality: float = 7.0,
    ):
        for name, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 16 or value % 2:
                raise ConfigError(f"video {name}: expected an even integer >= 16, got {value!r}")
        if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not (0 < fps <= 240):
            raise ConfigError(f"video fps: expected a number in (0, 240], got {fps!r}")
        self.path = check_video_path(Path(path))
        self.fps = float(fps)
        self.width, self.height = width, height
        self.frames = 0
        self._writer: Any = None
        self._quality = quality

    @property
    def _partial(self) -> Path:
        """Where the frames go until :meth:`close` renames the finished file to `path`."""
        return self.path.with_name(f".{self.path.stem}.partial.mp4")

    def _open(self) -> None:
        import imageio.v2 as imageio

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = imageio.get_writer(
            str(self._partial),
            format="FFMPEG",
            mode="I",
            fps=self.fps,
            codec="libx264",
            quality=self._quality,
            pixelformat="yuv420p",
            macro_block_size=2,
            ffmpeg_log_level="error",
        )

    def add(self, frame: np.ndarray) -> None:
        """Append one frame (height, width, 3), uint8 (or floats in [0, 1])."""
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[2] != 3:
            raise ValueError(f"video frame: expected shape (H, W, 3), got {frame.shape}")
        if frame.shape[:2] != (self.height, self.width):
            raise ValueError(
                f"video frame: expected {self.height}x{self.width} (HxW), got "
                f"{frame.shape[0]}x{frame.shape[1]}"
            )
        if frame.dtype != np.uint8:
            frame = (np.clip(frame, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        if self._writer is None:
            self._open()
        self._writer.append_data(frame)
        self.frames += 1

    def close(self) -> None:
        """Finish the file (nothing is written if no frame was added)."""
        if self._writer is not None:
            writer, self._writer = self._writer, None
            writer.close()
            os.replace(self._partial, self.path)

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def add_markers(
    scene: Any,
    markers: dict[str, np.ndarray],
    z: float,
    *,
    radius: float = 0.005,
    lift: float = 0.004,
    colours: dict[str, tuple[float, float, float, float]] | None = None,
) -> int:
    """Draw each marker set (name -> (K, 2) task-plane points) into `scene` (an
    :class:`mujoco.MjvScene` after ``update_scene``) as spheres of `radius` at the points,
    joined by capsules of 0.4 `radius`, `lift` above the plane z = `z` (each further set a
    little higher, so coincident sets stay visible). Colours from `colours`, then
    :data:`MARKER_COLOURS`, then :data:`OTHER_COLOURS`. Visual only (decor geoms, no physics).
    Stops quietly when the scene is full; returns the number of geoms added."""
    import mujoco

    table = {**MARKER_COLOURS, **(colours or {})}
    others = iter(OTHER_COLOURS * (1 + len(markers)))
    added = 0
    eye = np.eye(3).ravel()
    for layer, (name, points) in enumerate(markers.items()):
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        rgba = np.asarray(table.get(name) or next(others), dtype=np.float32)
        height = z + lift + 0.5 * radius * layer
        p3 = np.column_stack([pts, np.full(len(pts), height)])
        for i, p in enumerate(p3):
            if not np.all(np.isfinite(p)):
                continue
            for kind in ("sphere", "link"):
                if kind == "link" and (i == 0 or not np.all(np.isfinite(p3[i - 1]))):
                    continue
                if scene.ngeom >= scene.maxgeom:
                    return added
                g = scene.geoms[scene.ngeom]
                if kind == "sphere":
                    mujoco.mjv_initGeom(
                        g, mujoco.mjtGeom.mjGEOM_SPHERE, np.array([radius, 0, 0]), p, eye, rgba
                    )
                else:
                    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), p, eye, rgba)
                    mujoco.mjv_connector(
                        g, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.4 * radius, p3[i - 1], p
                    )
                g.category = mujoco.mjtCatBit.mjCAT_DECOR
                scene.ngeom += 1
                added += 1
    return added
