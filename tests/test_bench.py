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


def test_bench_mujoco_runs_the_variants_in_turn_and_names_what_could_not_run(monkeypatch):
    """Every variant gets `repeats` runs, taken in rounds (one run of each per round); a
    variant whose plant fails gets its reason, the others their speed relative to the hinge."""
    from mjcable.errors import PlantFailure
    from mjcable.tools import bench_mujoco

    order = []
    real_run = bench_mujoco._run_once

    def run_once(variant, task, segments, seconds):
        order.append(variant.label)
        if variant.label == "broken":
            raise PlantFailure("diverged: on purpose")
        return real_run(variant, task, segments, seconds)

    monkeypatch.setattr(bench_mujoco, "_run_once", run_once)
    variants = (
        bench_mujoco.Variant("default", "mujoco"),
        bench_mujoco.Variant(bench_mujoco.HINGE, "mujoco", {"planar": True, "on_table": False}),
        bench_mujoco.Variant("broken", "mujoco"),
    )
    rows = bench_mujoco.realtime_factors(
        segments=6, models=("mujoco",), seconds=0.2, repeats=2, variants=variants
    )
    timed = order[1:]  # after the plant's one warm-up run
    assert order[0] == "default"
    assert timed == ["default", bench_mujoco.HINGE, "broken", "default", bench_mujoco.HINGE]
    assert [r["variant"] for r in rows] == ["default", bench_mujoco.HINGE, "broken"]
    assert rows[2] == {"plant": "mujoco", "variant": "broken", "skipped": "diverged: on purpose"}
    assert rows[0]["rtf"] > 0 and rows[0]["vs_default_mm"] == 0.0
    assert rows[1]["vs_hinge"] == 1.0
    assert abs(rows[0]["vs_hinge"] - rows[0]["rtf"] / rows[1]["rtf"]) < 1e-12
