"""The response study of ``granfault reproduce``: its plan and its verdict rules on synthetic numbers."""

from __future__ import annotations

import math

import polars as pl
import pytest

from granfault.reproduce.plan import build_plan
from granfault.reproduce.studies import response as r


def test_plan_levels():
    """Every level plans: the scans branch from the base runs and their states task; quick stays
    within its CPU budget (~200 s on one thread) and scans no series; standard runs the 7 faults."""
    for level in ("quick", "standard", "full"):
        _, tasks = build_plan(level, ["response"])
        names = [t.name for t in tasks]
        assert len(set(names)) == len(names)
        for t in tasks:
            if t.name.startswith("response/") and t.func.endswith(":scan_task"):
                assert t.params["run"] in t.needs and t.params["states"] in t.needs
    _, quick = build_plan("quick", ["response"])
    assert sum(t.cost for t in quick if t.name.startswith("response/")) <= 220
    assert not [t for t in quick if "series" in t.name]
    _, std = build_plan("standard", ["response"])
    assert len([t for t in std if "series" in t.name]) == 7
    fig9 = next(t for t in std if t.name == "response/fig9-seed1").params["args"]
    assert "10,10/omega_af,1/omega_af" in fig9 and "0.1:40:10" in fig9


def test_rule_a1():
    assert r.rule_a1([], [], 0) == "undecided"
    assert r.rule_a1([1.02, 0.98, 1.04], [1.45], 3) == "reproduced"
    # the page: Eq. 4.1 holds with the gap, but the paper fault rings at 1.2–1.3π
    assert r.rule_a1([1.03, 1.04, 0.97, 1.16], [1.25, 1.27], 7) == "partly"
    assert r.rule_a1([1.02, 0.98], [1.45], 1) == "partly"  # one fault: the scaling is untested
    assert r.rule_a1([0.6, 0.7, 1.02], [1.2], 3) == "not reproduced"


def test_resolved():
    assert r._resolved(1.2, 1.16, at_band_edge=False)
    assert not r._resolved(0.383, 1.161, at_band_edge=False)  # the page's seed-1 end of run
    assert not r._resolved(1.2, 1.16, at_band_edge=True)


def test_rule_r1():
    assert r.rule_r1(n_slips=1, grows=True, advanced=True, linear=True) == "undecided"
    assert r.rule_r1(n_slips=6, grows=True, advanced=True, linear=True) == "reproduced"
    assert r.rule_r1(n_slips=6, grows=True, advanced=False, linear=True) == "partly"  # the page
    assert r.rule_r1(n_slips=6, grows=False, advanced=False, linear=False) == "not reproduced"


def test_rule_r2():
    assert r.rule_r2({"P+": -1, "sigma-": -1}, 6) == "not reproduced"  # odd in the load: the page
    assert r.rule_r2({"P+": 1, "sigma-": 1}, 6) == "reproduced"
    assert r.rule_r2({"P+": 1, "sigma-": 0}, 6) == "partly"
    assert r.rule_r2({"P+": 0, "sigma-": 0}, 6) == "undecided"
    assert r.rule_r2({"P+": 1, "sigma-": 1}, 1) == "undecided"


def test_rule_r3_r4():
    assert r.rule_r3(all_zero=True, n_slips=1, kinds_with_peak=0, n_kinds=4) == "not reproduced"
    assert r.rule_r3(all_zero=False, n_slips=1, kinds_with_peak=4, n_kinds=4) == "undecided"
    assert r.rule_r3(all_zero=False, n_slips=6, kinds_with_peak=4, n_kinds=4) == "reproduced"
    assert r.rule_r3(all_zero=False, n_slips=6, kinds_with_peak=1, n_kinds=4) == "partly"
    assert r.rule_r4(n_taus=1, all_zero=True, spread=math.inf) == "undecided"
    assert r.rule_r4(n_taus=3, all_zero=True, spread=math.inf) == "not reproduced"
    assert r.rule_r4(n_taus=3, all_zero=False, spread=1.2) == "reproduced"
    assert r.rule_r4(n_taus=3, all_zero=False, spread=4.0) == "not reproduced"


def test_rule_r5():
    assert r.binomial_tail(0, 5, 0.3) == pytest.approx(1.0)
    assert r.binomial_tail(2, 2, 0.5) == pytest.approx(0.25)
    kw = {"n_faults": 7, "n_defined": 0, "hits_dta": 0, "n_cases": 14, "n_omega": 15}
    assert r.rule_r5(**kw, hits_q=11) == "partly"  # the page: 11 of 14 at ω_AF, Δt_a = 0
    assert r.rule_r5(**kw, hits_q=2) == "not reproduced"  # as chance gives
    assert r.rule_r5(**{**kw, "n_faults": 2}, hits_q=11) == "undecided"
    assert r.rule_r5(**{**kw, "n_defined": 14, "hits_dta": 12}, hits_q=11) == "reproduced"


def test_rule_s1_s2():
    assert r.rule_s1(n_slips=1, near_slope=1.0, size_tested=True, after_tested=True) == "undecided"
    assert r.rule_s1(n_slips=4, near_slope=0.4, size_tested=False, after_tested=False) == "not reproduced"
    assert r.rule_s1(n_slips=4, near_slope=1.1, size_tested=False, after_tested=False) == "partly"
    assert r.rule_s1(n_slips=4, near_slope=1.1, size_tested=True, after_tested=True) == "reproduced"
    assert r.rule_s2(n_slips=1, grows_all=True, slipping=False, sooner=True) == "undecided"
    assert r.rule_s2(n_slips=4, grows_all=True, slipping=True, sooner=False) == "partly"  # the page
    assert r.rule_s2(n_slips=4, grows_all=True, slipping=False, sooner=True) == "reproduced"
    assert r.rule_s2(n_slips=4, grows_all=False, slipping=False, sooner=True) == "not reproduced"


def _table(kind_sign: dict[str, float], n_slips: int = 2) -> pl.DataFrame:
    rows = []
    for slip in range(n_slips):
        for kind, sign in kind_sign.items():
            for lead in (2.0, 40.0):
                for omega in (1.0, 2.0, 3.0):
                    dx = sign * (0.01 + 0.001 * slip) * (1.0 if lead < 10 else 0.2)
                    rows.append({"seed": 1, "slip": slip, "lead": lead, "kind": kind, "alpha": 0.005, "tau": 10.0,
                                 "omega": omega, "dx": dx, "response": dx / 0.005})
    return pl.DataFrame(rows)


def test_near_dx_and_per_lead():
    """The signed Δx near the slip: mean over slips of the median over ω, with its standard error."""
    df = _table({"P+": -1.0, "P-": 1.0})
    m, s, n = r._near_dx(df, "P+")
    assert n == 2 and m == pytest.approx(-0.0105) and s == pytest.approx(0.0005)
    curve = r._per_lead(df, "P-")
    assert curve["lead"].to_list() == [2.0, 40.0]
    assert curve["mean"][0] > curve["mean"][1]
