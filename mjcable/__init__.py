"""mjcable: planar cable shape control (Almaghout & Klimchik) on a mass-spring cable and a MuJoCo
capsule chain held by two KUKA iiwa 14 arms."""

__version__ = "0.1.0"
