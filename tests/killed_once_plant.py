"""A plant whose process is killed (SIGKILL) the first time it is built: a worker that dies
mid-run. The marker file named by MJCABLE_TEST_KILL_MARKER records that it happened once."""

from __future__ import annotations

import os
import signal
from pathlib import Path

from mjcable.plants.mass_spring import MassSpringPlant


class KilledOncePlant(MassSpringPlant):
    def __init__(self, task, **options):
        marker = Path(os.environ["MJCABLE_TEST_KILL_MARKER"])
        if not marker.exists():
            marker.write_text("killed\n")
            os.kill(os.getpid(), signal.SIGKILL)
        super().__init__(task, **options)
