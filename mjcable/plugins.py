"""Planners and plants from outside the package: a ``package.module:Class`` path, or a name
registered by an installed package under the entry-point groups ``mjcable.planners`` and
``mjcable.plants`` (``[project.entry-points."mjcable.planners"] mine = "pkg.mod:MyPlanner"``)."""

from __future__ import annotations

import importlib
from importlib.metadata import entry_points

from mjcable.errors import ConfigError


def resolve(spec: str, builtin: dict[str, str], group: str, flag: str, base: type | None = None):
    """The class that `spec` names: a built-in name (`builtin`: name -> "module:Class"), an
    entry point of `group`, or "module:Class". ConfigError naming `flag` if it cannot be found
    or is not a subclass of `base`."""
    if spec in builtin:
        target = builtin[spec]
    else:
        found = [ep for ep in entry_points(group=group) if ep.name == spec]
        if found:
            target = found[0].value
        elif ":" in spec:
            target = spec
        else:
            names = sorted({*builtin, *(ep.name for ep in entry_points(group=group))})
            raise ConfigError(
                f"{flag}: unknown name {spec!r}; expected one of {', '.join(names)} "
                "or package.module:Class"
            )
    module_name, _, attr = target.partition(":")
    if not module_name or not attr:
        raise ConfigError(f"{flag}: expected package.module:Class, got {spec!r}")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ConfigError(f"{flag}: cannot import {module_name!r} ({exc})") from None
    cls = getattr(module, attr, None)
    if not isinstance(cls, type):
        raise ConfigError(f"{flag}: {module_name!r} has no class {attr!r}")
    if base is not None and not issubclass(cls, base):
        raise ConfigError(
            f"{flag}: {target} is not a {base.__module__}.{base.__qualname__} subclass"
        )
    return cls


def is_known(spec: str, builtin: dict[str, str], group: str) -> bool:
    """Whether `spec` can name a class without importing anything: a built-in or an entry-point
    name, or anything of the form module:Class (checked when it is built)."""
    return (
        spec in builtin or ":" in spec or any(ep.name == spec for ep in entry_points(group=group))
    )
