"""Physics validation (issue 5), fast versions: the references against closed forms, each model at
N = 20 (corrected ends, continuum law) against the done-when bounds, the paper discretisation's
first order, checks that fail for a wrong model, and a quick `mjcable validate` run."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mjcable.validation import cases as C
from mjcable.validation import references as ref
from mjcable.validation import run_validation

MODELS = {"mass-spring": C.MassSpringModel(), "mujoco": C.MujocoChainModel()}

# ---------------------------------------------------------------------------------------------
# References


def test_beta_l_and_frequencies():
    assert ref.cantilever_beta_l(1) == pytest.approx(ref.BETA_L[0], abs=1e-4)
    assert ref.cantilever_beta_l(2) == pytest.approx(ref.BETA_L[1], abs=1e-4)
    for n in (1, 2, 3):
        b = ref.cantilever_beta_l(n)
        assert abs(math.cos(b) * math.cosh(b) + 1.0) < 1e-9 * math.cosh(b)
    w = ref.cantilever_frequencies(2.0, 0.5, 1.5)
    assert w == pytest.approx([1.8751**2 * math.sqrt(4.0 / 1.5**4), 4.6941**2 * 2 / 1.5**2], 1e-4)


def test_elastica_small_load_is_linear_beam_theory():
    p = 1e-3
    sol = ref.cantilever_elastica(-p)
    assert -sol.tip[1] == pytest.approx(ref.cantilever_tip_deflection(p, 1.0, 1.0), rel=1e-6)
    assert -sol.tip_angle == pytest.approx(p / 2, rel=1e-6)  # P L^2 / (2 E I)
    s = np.linspace(0, 1, 11)
    assert np.allclose(sol.shape(s)[:, 1], -p * (s**2 / 2 - s**3 / 6), rtol=0, atol=1e-9)


@pytest.mark.parametrize("p", [1.0, 3.0])
def test_elastica_large_load_matches_the_elliptic_closed_form(p):
    sol = ref.cantilever_elastica(-p)
    x, y, angle = ref.cantilever_elliptic(p)
    assert sol.tip == pytest.approx([x, -y], abs=1e-9)
    assert -sol.tip_angle == pytest.approx(angle, abs=1e-9)
    # inextensible: |r'| = 1, so the chord of the first 1 % is ~1 % long
    assert np.linalg.norm(sol.shape(0.01)) == pytest.approx(0.01, rel=1e-4)
    if p == 3.0:
        assert math.degrees(-sol.tip_angle) > 45.0  # "tip rotation past 45 degrees"


def test_buckled_elastica_matches_the_elliptic_closed_form():
    b = ref.buckled_elastica(C.COMPRESSION)
    k, _alpha, load, height = ref.buckled_elliptic(C.COMPRESSION)
    assert b.shape(1.0) == pytest.approx([1 - C.COMPRESSION, 0.0], abs=1e-10)
    assert -b.force[0] == pytest.approx(load, rel=1e-8)
    assert b.force[1] == pytest.approx(0.0, abs=1e-8)
    assert b.height == pytest.approx(height, rel=1e-8)
    assert load > 4 * math.pi**2  # beyond the first buckling load
    # symmetric about the middle, clamped flat at both ends
    s = np.linspace(0, 1, 21)
    pts = b.shape(s)
    assert np.allclose(pts[:, 1], pts[::-1, 1], atol=1e-9)
    assert abs(b.angle(0.0)) < 1e-10 and abs(b.angle(1.0)) < 1e-10


# ---------------------------------------------------------------------------------------------
# Models at N = 20, corrected ends, continuum law: the done-when bounds


@pytest.mark.parametrize("name", list(MODELS))
def test_models_meet_the_bounds_at_n20(name):
    m = MODELS[name]
    n, end, law = C.CHECK_N, "corrected", "continuum"
    rows = [
        C.case_small_load(m, n, end, law),
        C.case_large_load(m, n, end, law)[0],
        C.case_buckling(m, n, end, law),
        C.case_frequencies(m, n, end, law)[0],
    ]
    for r in rows:
        assert r["tolerance"] == C.TOLERANCES[r["case"]]
        assert r["passed"], (r["case"], r["error"], r["tolerance"])
    assert rows[0]["tolerance"] == 2e-3 and rows[2]["tolerance"] == 5e-3


def test_mujoco_simulated_frequency_agrees_with_its_eigenproblem():
    m = MODELS["mujoco"]
    w_eig = m.frequencies(10, "corrected", "continuum")
    w_sim, info = m.simulated_frequencies(10, "corrected", "continuum", periods=5)
    assert w_sim == pytest.approx(w_eig, rel=2e-4)
    assert info["simulated_s"] > 5 * 2 * math.pi / w_eig[0] * 0.99


def _order(model, case_fn, end, ns=(10, 20, 40), pick=0):
    rows = []
    for n in ns:
        r = case_fn(model, n, end, "continuum")
        rows.append(r[pick] if isinstance(r, list) else r)
    return C.fitted_order([r["spacing"] for r in rows], [r["error"] for r in rows])


@pytest.mark.parametrize("name", list(MODELS))
def test_orders_paper_first_corrected_second(name):
    m = MODELS[name]
    for fn in (C.case_small_load, C.case_large_load, C.case_buckling):
        paper = _order(m, fn, "paper")
        corrected = _order(m, fn, "corrected")
        assert 0.8 < paper < 1.3, (fn.__name__, paper)
        assert corrected >= C.MIN_ORDER, (fn.__name__, corrected)
    # the figure: the paper clamp leaves ~3 % of L at N = 20 on case 2
    r = C.case_large_load(m, 20, "paper", "continuum")[0]
    assert 0.02 < r["error"] < 0.05 and r["passed"] is None


# ---------------------------------------------------------------------------------------------
# The checks can fail


@pytest.mark.parametrize("name", list(MODELS))
def test_a_wrong_bending_law_fails(name):
    m = MODELS[name]
    tol = C.TOLERANCES
    small = C.case_small_load(m, 20, "corrected", "paper", tolerance=tol["1-cantilever-small-load"])
    assert small["passed"] is False and small["value"] == pytest.approx(-2 / 3, abs=0.01)
    freq = C.case_frequencies(m, 20, "corrected", "paper", tolerance=tol["4-frequency-1"])[0]
    assert freq["passed"] is False
    assert freq["value"] == pytest.approx(math.sqrt(3) - 1, abs=0.01)


@pytest.mark.parametrize("cls", [C.MassSpringModel, C.MujocoChainModel])
def test_a_drifted_stiffness_fails(cls):
    m = cls(stiffness_factor=1.02)  # 2 % too stiff
    assert C.case_small_load(m, 20, "corrected", "continuum")["passed"] is False
    assert C.case_large_load(m, 20, "corrected", "continuum")[0]["passed"] is False


def test_law_verdict_and_order_fit():
    assert C.fitted_order([0.1, 0.05, 0.025], [4e-2, 1e-2, 2.5e-3]) == pytest.approx(2.0)
    recs = C.bending_law_records({"mass-spring": MODELS["mass-spring"]})
    assert C.law_verdict(recs) == {"mass-spring": "continuum"}


# ---------------------------------------------------------------------------------------------
# The command


@pytest.mark.slow
def test_quick_validate_writes_the_report(tmp_path):
    code = run_validation(tmp_path, quick=True)
    assert code == 0
    records = json.loads((tmp_path / "validation.json").read_text())
    for r in records:
        assert {"case", "model", "n", "error", "tolerance", "passed"} <= set(r)
    cases = {r["case"].split("-")[0] for r in records}
    assert cases == {str(k) for k in range(1, 9)}
    judged = [r for r in records if r["passed"] is not None]
    assert judged and all(r["passed"] for r in judged)
    md = (tmp_path / "validation.md").read_text()
    assert "| Case | Model | Ends |" in md and "N=40" in md
    for k in range(1, 9):
        assert f"## {k}." in md
    assert len(list(tmp_path.glob("case*.png"))) == 8
    # drift guards for the shipped-task cases
    stretch = [r for r in records if r["case"] == "5-stretch"]
    assert stretch and max(r["error"] for r in stretch) < C.MAX_STRAIN
    cross = [r for r in records if r["case"] == "8-cross-model"]
    assert cross
    for r in cross:
        L = 0.7
        assert r["unsettled_m"] < 1e-5
        if r["end_treatment"] == "paper":  # both first order, at 10 points vs 20 capsules
            assert r["error"] < 0.05 * L
        else:
            assert r["error"] < 0.015 * L
            assert r["from_rod_m"]["mujoco"] < 0.003 * L
