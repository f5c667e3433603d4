"""Collision proxies: capsules covering the arms' Menagerie collision spheres, for the IK's
arm-arm collision avoidance (:class:`mjcable.plants.iiwa.ik.DualArmIK`) and the arm distance
(:class:`mjcable.plants.iiwa.distance.ArmDistance`)."""

from __future__ import annotations

import mujoco
import numpy as np

from mjcable.plants.iiwa.scene import ARMS

#: Collision bit of the IK's arm-arm avoidance geoms (proxies and gripper spheres; only the IK
#: model has them set).
IK_COLLISION_BIT = 4

#: Links left out of the IK's arm-arm collision pairs: the bases are fixed and each link 1
#: only turns about its own base axis, within 0.14 m of it, and the bases are 0.3 m apart.
IK_COLLISION_SKIP = ("base", "link1")

#: A capsule: centre, quaternion of its z axis, radius, half length.
Capsule = tuple[np.ndarray, np.ndarray, float, float]


def add_collision_proxies(spec: mujoco.MjSpec) -> dict[str, list[str]]:
    """Cover every arm link's Menagerie collision spheres with one to three capsules (group 5,
    named ``<body>_proxy<k>``); the grippers keep their two spheres. Returns, per arm, the
    names of these geoms, on which the IK's collision avoidance acts (~14 per arm instead of
    ~46 spheres: ~200 pairs instead of ~2200 keep the QP small). Sets their collision bits to
    :data:`IK_COLLISION_BIT` and clears the Menagerie spheres' bits."""
    out: dict[str, list[str]] = {arm: [] for arm in ARMS}
    for body in spec.bodies:
        arm = body.name.split("/")[0]
        if arm not in ARMS:
            continue
        spheres = [g for g in body.geoms if g.type == mujoco.mjtGeom.mjGEOM_SPHERE and g.group == 3]
        if not spheres:
            continue
        if body.name == f"{arm}/gripper":
            for g in spheres:
                g.contype = g.conaffinity = IK_COLLISION_BIT
                out[arm].append(g.name)
            continue
        for g in spheres:
            g.contype = g.conaffinity = 0
        centers = np.array([g.pos for g in spheres], dtype=float)
        radii = np.array([g.size[0] for g in spheres], dtype=float)
        for k, (pos, quat, radius, half) in enumerate(_capsule_cover(centers, radii)):
            name = f"{body.name}_proxy{k}"
            body.add_geom(
                name=name,
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                pos=list(pos),
                quat=list(quat),
                size=[radius, half, 0.0],
                contype=IK_COLLISION_BIT,
                conaffinity=IK_COLLISION_BIT,
                group=5,
                rgba=[0.2, 0.6, 1.0, 0.3],
            )
            out[arm].append(name)
    return out


def arm_collision_geoms(
    model: mujoco.MjModel, arm: str, skip: tuple = IK_COLLISION_SKIP
) -> list[int]:
    """Ids of one arm's IK collision geoms (see :func:`add_collision_proxies`), without those
    of the links in `skip`."""
    out = []
    for g in range(model.ngeom):
        body = model.body(model.geom_bodyid[g]).name
        if (
            body.split("/")[0] == arm
            and body.split("/")[-1] not in skip
            and model.geom_contype[g] == IK_COLLISION_BIT
        ):
            out.append(g)
    return out


def _capsule_cover(centers: np.ndarray, radii: np.ndarray, depth: int = 0) -> list[Capsule]:
    """Capsules that together contain all the spheres: one enclosing capsule, split in two
    along the centres' principal direction (up to twice) while it is more than 20 % fatter than
    the largest sphere."""
    capsule = _enclosing_capsule(centers, radii)
    if capsule[2] <= 1.2 * radii.max() or len(centers) <= 2 or depth >= 2:
        return [capsule]
    mean = centers.mean(axis=0)
    _, _, vt = np.linalg.svd(centers - mean)
    order = np.argsort((centers - mean) @ vt[0])
    k = len(centers) // 2
    low, high = order[: k + 1], order[k:]
    return _capsule_cover(centers[low], radii[low], depth + 1) + _capsule_cover(
        centers[high], radii[high], depth + 1
    )


def _enclosing_capsule(centers: np.ndarray, radii: np.ndarray) -> Capsule:
    """A capsule (pos, quat of its z axis, radius, half length) containing all the spheres:
    axis along the centres' principal direction, spanning their projections."""
    mean = centers.mean(axis=0)
    if len(centers) == 1:
        return mean, np.array([1.0, 0.0, 0.0, 0.0]), float(radii[0]), 1e-4
    _, _, vt = np.linalg.svd(centers - mean)
    axis = vt[0]
    t = (centers - mean) @ axis
    off = centers - mean - np.outer(t, axis)
    radius = float(np.max(np.linalg.norm(off, axis=1) + radii))
    lo, hi = float(t.min()), float(t.max())
    pos = mean + 0.5 * (lo + hi) * axis
    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, axis)
    return pos, quat, radius, max(0.5 * (hi - lo), 1e-4)
