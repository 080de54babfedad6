"""The endogenous study of ``granfault reproduce``: its tasks per level and the verdict rules of E1–E6.

The rules are checked on the pooled tables of docs/results/endogenous (they must give the page's
verdicts), on those tables with fewer slips (undecided) and on small synthetic tables that flip
each part of a rule."""

import json
import math
from pathlib import Path

import polars as pl
import pytest

from granfault.reproduce.studies import endogenous as E
from granfault.reproduce.studies.fault import base_runs

DOCS = Path(__file__).resolve().parents[1] / "docs" / "results" / "endogenous"


@pytest.fixture(scope="module")
def page():
    return E.read_pool(DOCS / "pool"), E.read_pool(DOCS / "driven")


def test_the_pages_tables_give_the_pages_verdicts(page):
    pool, driven = page
    got = {v.claim: v.verdict for v in (E.e1(pool), E.e2(pool), E.e3(pool, driven), E.e4(pool), E.e5(pool, driven),
                                        E.e6(pool))}
    assert got == {"E1": "partly", "E2": "not reproduced", "E3": "partly", "E4": "partly", "E5": "partly",
                   "E6": "partly"}


def test_every_verdict_states_its_rule_and_numbers_with_sample_sizes(page):
    pool, driven = page
    for v in (E.e1(pool), E.e2(pool), E.e3(pool, driven), E.e4(pool), E.e5(pool, driven), E.e6(pool)):
        assert v.details[0].startswith("Rule: ")
        assert v.numbers and all(n.n == 10 for n in v.numbers)
    rat = E.e3(pool, driven).numbers[0]
    assert rat.value == pytest.approx(7.39, abs=0.01) and rat.error == pytest.approx(0.41, abs=0.01)


def _fewer(pool: dict, n: int) -> dict:
    return {k: (df.with_columns(pl.lit(n).alias("n_slips")) if "n_slips" in df.columns else df)
            for k, df in pool.items()}


def test_fewer_than_four_slips_are_undecided_with_their_numbers(page):
    pool = _fewer(page[0], 3)
    for v in (E.e1(pool), E.e2(pool), E.e3(pool), E.e4(pool), E.e5(pool), E.e6(pool)):
        assert v.verdict == "undecided"
        assert "3" in v.summary and v.numbers
    assert E.e3(_fewer(page[0], 4)).verdict == "partly"


def _rattlers(held: float, contacts: float, se: float = 0.004) -> dict:
    return {"rattlers_pooled": pl.DataFrame({"slips": ["all"], "fraction_held_mean_mean": [held],
                                             "fraction_held_mean_se": [se], "fraction_contacts_mean_mean": [contacts],
                                             "fraction_contacts_mean_se": [se], "n_slips": [10]})}


def test_e3_needs_both_criteria_below_ten_percent_beyond_two_errors():
    assert E.e3(_rattlers(0.05, 0.07)).verdict == "reproduced"
    assert E.e3(_rattlers(0.05, 0.22)).verdict == "partly"
    assert E.e3(_rattlers(0.12, 0.22)).verdict == "not reproduced"
    assert E.e3(_rattlers(0.095, 0.095)).verdict == "not reproduced"  # 9.5 % + 2 × 0.4 % is not below 10 %


def _angles(rows: list[tuple[str, float, float, float]], se: float = 0.01) -> dict:
    """angle_fractions_pooled of (perturbation, lead, near_90, below_45) rows, raw backbone."""
    return {"angle_fractions_pooled": pl.DataFrame(
        [{"perturbation": p, "phase": "before", "offset": lead, "reference": "raw", "grains": "backbone",
          "near_90_mean": n90, "near_90_se": se, "below_45_mean": b45, "below_45_se": se,
          "within_45_of_z_mean": 2 * b45, "within_45_of_z_se": se, "n_slips": 10} for p, lead, n90, b45 in rows])}


def test_e5_peak_at_90_and_spread_near_the_slip():
    spread = _angles([("none", 20, 0.5, 0.03), ("none", 5, 0.3, 0.12)])
    assert E.e5(spread).verdict == "reproduced"
    assert E.e5(_angles([("none", 20, 0.5, 0.03), ("none", 5, 0.5, 0.04)])).verdict == "partly"
    assert E.e5(_angles([("none", 20, 0.2, 0.14), ("none", 5, 0.2, 0.14)])).verdict == "not reproduced"


def test_e6_weight_near_zero_and_time_independence():
    base = [("none", 20, 0.5, 0.03), ("none", 5, 0.5, 0.03)]
    assert E.e6(_angles([*base, ("P+", 20, 0.1, 0.3), ("P+", 5, 0.1, 0.3)])).verdict == "reproduced"
    assert E.e6(_angles([*base, ("P+", 20, 0.1, 0.3), ("P+", 5, 0.15, 0.22)])).verdict == "partly"
    assert E.e6(_angles([*base, ("P+", 20, 0.5, 0.03), ("P+", 5, 0.3, 0.03)])).verdict == "not reproduced"


def _chat(af: dict[float, tuple[float, float]], off_sel: float, after_c: float, se: float = 0.1) -> dict:
    """chat_pooled (xyz, raw) with |Ĉ| and selectivity at ω_AF per lead (``af``: lead -> (C_hat,
    selectivity); errors ``se`` × value), selectivity ``off_sel`` off ω_AF, and |Ĉ| ``after_c``
    after the slip; with a lines table whose near-bucket line is inside the window."""
    rows = []
    for phase, points in (("before", af), ("after", {5.0: (after_c, 2.0), 20.0: (after_c, 2.0)})):
        for off, (c, s) in points.items():
            for label in (*E.AF_LABELS, *E.OFF_LABELS):
                cc, ss = (c, s) if label in E.AF_LABELS else (0.3 * c, off_sel)
                rows.append({"component": "xyz", "reference": "raw", "phase": phase, "offset": off, "label": label,
                             "C_hat_mean": cc, "C_hat_se": se * cc, "selectivity_mean": ss,
                             "selectivity_se": se * ss, "n_slips": 10})
    lines = pl.DataFrame({"component": ["xyz"], "reference": ["raw"], "bucket": ["near"], "line_inside_mean": [0.9],
                          "line_inside_se": [0.1], "n_slips": [10]})
    return {"chat_pooled": pl.DataFrame(rows), "lines_pooled": lines}


def test_e2_a_selective_line_growing_into_the_slip_is_reproduced_a_broadband_bump_is_not():
    grows = {40.0: (0.001, 2.0), 30.0: (0.001, 2.0), 20.0: (0.003, 4.0), 5.0: (0.02, 10.0), 1.0: (0.04, 20.0)}
    assert E.e2(_chat(grows, off_sel=1.2, after_c=0.005)).verdict == "reproduced"
    assert E.e2(_chat(grows, off_sel=50.0, after_c=0.005)).verdict == "partly"
    bump = {40.0: (0.001, 3.0), 30.0: (0.001, 3.0), 12.0: (0.012, 3.2), 5.0: (0.009, 3.0), 1.0: (0.006, 3.0)}
    assert E.e2(_chat(bump, off_sel=50.0, after_c=0.002)).verdict == "not reproduced"
    # a peak at lead 1 within its own scatter of the after-slip level does not count
    flat = {40.0: (0.001, 2.0), 30.0: (0.001, 2.0), 5.0: (0.02, 10.0), 1.0: (0.021, 10.0)}
    assert E.e2(_chat(flat, off_sel=1.2, after_c=0.02)).verdict == "partly"


def test_e1_oscillation_amplitudes_decide_each_phase():
    osc = {40.0: (0.005, 2.0), 30.0: (0.005, 2.0), 5.0: (0.05, 10.0), 1.0: (0.05, 10.0)}
    assert E.e1(_chat(osc, off_sel=1.0, after_c=0.05)).verdict == "reproduced"
    none_before = {40.0: (0.005, 2.0), 30.0: (0.005, 2.0), 5.0: (0.01, 3.0), 1.0: (0.01, 3.0)}
    assert E.e1(_chat(none_before, off_sel=1.0, after_c=0.05)).verdict == "partly"
    regular = {40.0: (0.05, 9.0), 30.0: (0.05, 9.0), 5.0: (0.01, 3.0), 1.0: (0.01, 3.0)}
    assert E.e1(_chat(regular, off_sel=1.0, after_c=0.005)).verdict == "not reproduced"


def _orbits(**over: float) -> dict:
    vals = {"major_within_30_of_x": 0.9, "planarity": 0.09, "flatness": 0.25, "omega_x": 1.6 * math.pi,
            "omega_x_near_af": 0.8, "af_z_over_x": 0.5, **over}
    row = {"lead": 30.0, **{f"{k}_mean": v for k, v in vals.items()}, **{f"{k}_se": 0.02 for k in vals},
           "n_slips": 10}
    return {"orbits_pooled": pl.DataFrame([row, {**row, "lead": 5.0}])}


def test_e4_orbits_along_x_planar_at_omega_af_with_z_weaker():
    assert E.e4(_orbits()).verdict == "reproduced"
    assert E.e4(_orbits(omega_x_near_af=0.01, af_z_over_x=1.9)).verdict == "partly"
    assert E.e4(_orbits(major_within_30_of_x=0.13, planarity=0.5, omega_x_near_af=0.01, af_z_over_x=1.9)).verdict \
        == "not reproduced"


def test_target_slip_takes_the_kth_complete_large_slip_after_t40():
    slips = pl.DataFrame({"t_start": [10.0, 500.0, 900.0, 1200.0, 1700.0], "t_end": [30.0, 520.0, 990.0, 1300.0,
                                                                                     1800.0],
                          "size": [5.0, 0.5, 3.0, 4.0, 6.0], "complete": [True, True, True, True, False]})
    assert E.target_slip(slips, 1) == {"slip": 2, "t_s": 900.0, "t_end": 990.0, "size": 3.0}
    assert E.target_slip(slips, 2)["slip"] == 3
    with pytest.raises(RuntimeError, match="2 complete slip"):
        E.target_slip(slips, 3)


@pytest.mark.parametrize("level,n_slips", [("quick", 2), ("standard", 10), ("full", 20)])
def test_tasks_one_per_seed_and_slip_then_the_pool(level, n_slips):
    tasks = E.tasks(level)
    slips, pool = tasks[:-1], tasks[-1]
    assert len(slips) == n_slips and pool.name == "endogenous/pool"
    assert set(pool.needs) == {t.name for t in slips} | set(base_runs(level))
    for t in slips:
        assert t.resumable and t.cost > 0 and len(t.needs) == 1 and t.needs[0] in base_runs(level)
        json.dumps(dict(t.params))
    assert (slips[0].params["driven"] is None) == (level == "quick")
    if level == "standard":  # the page's protocol
        p = slips[0].params
        assert len(p["leads"]) == 15 and p["after"] == (1, 5, 20, 60) and p["trajectory"] == (30, 20, 5)
        assert E.OMEGA_AF == 3.96
    assert sum(t.cost for t in tasks) < (200 if level == "quick" else 1e5)
