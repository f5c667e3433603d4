#!/usr/bin/env bash
# The package as a user gets it: build a wheel, install it into a fresh virtual environment and,
# from a folder outside the repository, run one mujoco-iiwa task, `reproduce` and `compare` on
# the packaged tasks, and load an exported scene from yet another folder.
# The venv reuses the installed dependencies (--system-site-packages) and gets only the wheel.
# Usage: bash scripts/check_wheel.sh   (from anywhere; about a minute on 2 cores)
set -euo pipefail
REPO="$(cd "$(dirname "$0")/.." && pwd)"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
PY="${PYTHON:-python3}"

# The Menagerie as the tests find it (tests/conftest.py): $MJCABLE_MENAGERIE, else the sibling
# ../shared/menagerie, else robot_descriptions' download.
if [ -z "${MJCABLE_MENAGERIE:-}" ] && [ -d "$REPO/../shared/menagerie" ]; then
    export MJCABLE_MENAGERIE="$(cd "$REPO/../shared/menagerie" && pwd)"
fi
export MUJOCO_GL="${MUJOCO_GL:-egl}"

step() { printf '\n== %s\n' "$*"; }

step "build the wheel (from a copy of the sources: no stale build/ in the repository)"
mkdir -p "$WORK/src" "$WORK/dist"
(cd "$REPO" && tar --exclude=__pycache__ -cf - pyproject.toml README.md mjcable) \
    | tar -xf - -C "$WORK/src"
# Build isolation needs the build requirements from an index; without one, build in place.
(cd "$WORK/src" && "$PY" -m pip wheel -q --retries 1 --timeout 20 --no-deps -w "$WORK/dist" . 2>/dev/null) \
    || (cd "$WORK/src" && "$PY" -m pip wheel -q --no-deps --no-build-isolation -w "$WORK/dist" .)
WHEEL="$(ls "$WORK"/dist/mjcable-*.whl)"
"$PY" - "$WHEEL" <<'EOF'
import sys, zipfile
names = zipfile.ZipFile(sys.argv[1]).namelist()
for folder in ("models/", "tasks/", "benchmarks/"):
    count = sum(n.startswith(f"mjcable/data/{folder}") for n in names)
    print(f"wheel: mjcable/data/{folder} {count} files")
    assert count, f"{folder} missing from the wheel"
EOF

step "install it into a fresh venv"
"$PY" -m venv --system-site-packages "$WORK/venv"
VPY="$WORK/venv/bin/python"
"$VPY" -m pip install -q --no-deps --no-index "$WHEEL"
export PATH="$WORK/venv/bin:$PATH"
mkdir -p "$WORK/user"
cd "$WORK/user"  # outside the repository, no tasks/ or models/ here
"$VPY" - "$WORK/venv" <<'EOF'
import sys
from pathlib import Path
import mjcable
from mjcable import resources
where = Path(mjcable.__file__).resolve()
print(f"mjcable imported from {where.parent}")
assert Path(sys.argv[1]).resolve() in where.parents, "not the wheel's copy"
assert resources.default_tasks() == resources.tasks_dir()
EOF
TASK="$("$VPY" -c 'from mjcable.resources import shipped_task; print(shipped_task("bideform-tc1"))')"

step "one mujoco-iiwa task: mjcable run $TASK"
mjcable run "$TASK" --model mujoco-iiwa --out run-iiwa --quiet --max-wall-time 240
test -s run-iiwa/result.json

step "reproduce --model mass-spring --planners equilibrium (packaged tasks)"
mjcable reproduce --model mass-spring --planners equilibrium --out reproduce --no-plots --quiet
test -s reproduce/report.md

step "compare --models mass-spring --planners equilibrium (packaged tasks)"
mjcable compare --models mass-spring --planners equilibrium --out compare --no-plots --quiet
test -s compare/report.md

step "export-scene, loaded from another folder"
mjcable export-scene bideform-tc1 --out "$WORK/user/cell"
mkdir -p "$WORK/elsewhere"
cd "$WORK/elsewhere"
"$VPY" - <<'EOF'
import mujoco
m = mujoco.MjModel.from_xml_path("../user/cell/scene.xml")
d = mujoco.MjData(m)
mujoco.mj_resetDataKeyframe(m, d, m.key("initial").id)
mujoco.mj_step(m, d, nstep=100)
print(f"exported scene loads: {m.nbody} bodies, {m.nq} qpos, keyframe 'initial', 0.2 s stepped")
EOF

step "wheel check passed"
