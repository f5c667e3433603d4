"""The `benchmark` and `engines` speed targets run the published sets' jobs as `mjcable benchmark`
does and report every run; here on a two-task copy (figures are printed, never asserted)."""

from __future__ import annotations

import shutil

from mjcable import resources
from mjcable.tools import bench


def test_the_benchmark_target_runs_each_set_on_its_plants(tmp_path, monkeypatch):
    source = resources.benchmarks_dir() / "reconfig-mass-spring" / "tasks"
    folder = tmp_path / "mini" / "tasks"
    folder.mkdir(parents=True)
    for path in sorted(source.glob("*gentle*.toml"))[:2]:
        shutil.copy(path, folder)
    monkeypatch.setattr(resources, "benchmarks_dir", lambda: tmp_path)
    sets = (("mini", ("mass-spring",)),)
    rows = bench.bench_benchmark(planners=("equilibrium",), sets=sets)
    assert len(rows) == 1 and rows[0]["engine"] == "local" and "error" not in rows[0]
    assert rows[0]["runs"] == 2 and rows[0]["succeeded"] == 2
    assert (
        set(rows[0]["run_time_s"]) == {"mass-spring"} and rows[0]["run_time_s"]["mass-spring"] > 0
    )
    text = bench.format_benchmark_rows(rows, ("equilibrium",), sets)
    assert "(mini on mass-spring; planners equilibrium" in text
    assert "local  2 runs (2 succeeded)" in text
