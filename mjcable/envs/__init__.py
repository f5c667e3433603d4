"""Gymnasium environments: ``mjcable/CableShape-v0``, a
:class:`~mjcable.envs.cable_shape.CableShapeEnv`.

Importing this module registers the id; ``gymnasium.make("mjcable.envs:mjcable/CableShape-v0",
task=..., model=...)`` imports it by itself."""

from __future__ import annotations

import gymnasium

from mjcable.envs.cable_shape import CableShapeEnv

ENV_ID = "mjcable/CableShape-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="mjcable.envs.cable_shape:CableShapeEnv")

__all__ = ["ENV_ID", "CableShapeEnv"]
