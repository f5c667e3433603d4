"""The validation report: ``validation.json`` (the records), ``validation.md``
(:mod:`~mjcable.validation.report.markdown`, its tables in
:mod:`~mjcable.validation.report.tables`) and one figure per case
(:mod:`~mjcable.validation.report.figures`, matplotlib, Agg backend)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from mjcable.validation.report.figures import figures
from mjcable.validation.report.markdown import markdown

__all__ = ["write_report", "figures", "markdown"]

#: Array-valued fields kept for the figures only (not written to validation.json).
_BULKY = ("points", "shapes", "desired")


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
