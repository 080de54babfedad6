"""The vibration study (V1–V5): its tasks, its verdict rules on synthetic numbers whose answer is
known, and its verdicts on the scans of docs/results/vibration.md (the standard level's data)."""

from pathlib import Path

import numpy as np
import polars as pl
import pytest

from granfault.reproduce.plan import Context
from granfault.reproduce.studies import vibration as vib

DOCS = Path(__file__).resolve().parents[1] / "docs" / "results" / "vibration"


def test_task_names_are_unique_and_quick_fits_its_budget():
    for level in ("quick", "standard", "full"):
        names = [t.name for t in vib.tasks(level)]
        assert len(names) == len(set(names))
        assert all(n.startswith("vibration/") for n in names)
    assert sum(t.cost for t in vib.tasks("quick")) < 160


def test_standard_mirrors_the_page_commands():
    tasks = {t.name: t.params["args"] for t in vib.tasks("standard")}
    review = [a for n, a in tasks.items() if n.startswith("vibration/bed-review-")]
    assert len(review) == 8 and all(a[:2] == ["--preset", "review"] for a in review)
    assert sum(n.startswith("vibration/fault-") for n in tasks) == 6
    assert tasks["vibration/fault-eta3-s4"] == ["--preset", "demo", "--seed", "4", "--damping", "3"]
    assert "--window" in tasks["vibration/bed-stiff2e6-e0.9-0.9"]


def test_friction_onset_needs_a_significant_and_sizeable_drop():
    f = np.array([0.1, 0.15, 0.2, 0.25])
    err = np.full(4, 0.001)
    # 3 % below μ0 is beyond 3σ but not a drop; 20 % is
    assert vib.friction_onset(f, np.array([0.29, 0.29, 0.24, 0.2]), err, 0.3, 0.001) == 2
    # a large drop within the scatter does not count
    assert vib.friction_onset(f, np.array([0.29, 0.29, 0.24, 0.2]), np.full(4, 0.05), 0.3, 0.05) is None


def test_within_step_and_v1_rule():
    f = np.array([0.1, 0.2, 0.3])
    assert vib.within_step(f, 1, 0.25) and vib.within_step(f, 1, 0.1)
    assert not vib.within_step(f, 1, 0.31) and vib.within_step(f, 2, 5.0)
    assert vib.v1_rule({0.0: True, 1.0: True}) == "reproduced"
    assert vib.v1_rule({0.0: True, 3.0: False}) == "partly"
    assert vib.v1_rule({0.0: False, 3.0: False}) == "not reproduced"
    assert vib.v1_rule({0.0: None, 3.0: True}) == "not reproduced"


def test_v2_rule():
    assert vib.v2_rule(recovers=True, minimum_at_f2=True, midpoint_at_f2=True) == "reproduced"
    assert vib.v2_rule(recovers=True, minimum_at_f2=True, midpoint_at_f2=False) == "partly"
    assert vib.v2_rule(recovers=False, minimum_at_f2=True, midpoint_at_f2=True) == "not reproduced"


def test_v3_slow_fast_slow_beyond_the_errors():
    v = np.array([0.002, 0.05, 0.1, 0.06, 0.002])
    good = vib.v3_curve(v, np.full(5, 0.005))
    assert good["rise"] and good["fall"]
    assert vib.v3_rule([good, good]) == "reproduced"
    # the same shape within its own scatter is no peak
    noisy = vib.v3_curve(v, np.full(5, 0.05))
    assert not noisy["rise"] and not noisy["fall"]
    assert vib.v3_rule([good, noisy]) == "partly"
    assert vib.v3_rule([noisy]) == "not reproduced"
    # fast until the end: it never slows down again
    rising = vib.v3_curve(np.array([0.002, 0.05, 0.1]), np.full(3, 0.005))
    assert rising["rise"] and not rising["fall"]


def _v4(ratio, err, amps=(0.025, 0.025, 0.05, 0.05), e=(0.5, 0.9, 0.5, 0.9)):
    e = np.array(e)
    return vib.v4_rule(np.array(ratio), np.array(err), np.array(amps), e, e)


def test_v4_rule():
    assert _v4([1.0, 1.01, 0.99, 1.0], [0.02] * 4)[0] == "reproduced"
    verdict, facts = _v4([0.8, 0.82, 0.9, 0.98], [0.005] * 4)
    assert verdict == "partly" and facts["offset"] and facts["e_trend"] and facts["a_shift"]
    # well outside the band about Eq. 3.11
    assert _v4([0.6, 0.62, 0.9, 0.98], [0.005] * 4)[0] == "not reproduced"
    # just outside it, but within the errors
    assert _v4([0.75, 0.8, 0.9, 0.98], [0.02] * 4)[0] == "partly"
    assert _v4([1.0, 1.0, 1.0, 1.0], [np.nan] * 4)[0] == "undecided"
    assert _v4([1.0, np.nan, 1.0, 1.0], [0.01] * 4)[0] == "not reproduced"


def _transitions(f2_over_f1, e=(0.5, 0.7, 0.8, 0.9), sem=0.2, kn=2000.0, a=0.05):
    n = len(e)
    return pl.DataFrame({"A": [a] * n, "e_g": list(e), "e_b": list(e), "kn": [kn] * n, "f1_theory": [1.0] * n,
                         "f2_over_f1": list(f2_over_f1), "f2_seed_sem": [sem] * n, "f2_seed_n": [3.0] * n})


def test_v5_fits_accept_the_law_and_reject_a_saturation():
    e = np.array([0.5, 0.7, 0.8, 0.9])
    law = vib.f2_fits(_transitions(2.0 / (1 - e**2)))
    assert law["chi2_dof0"][0] < 1e-12 and law["slope0"][0] == pytest.approx(2.0)
    assert vib.v5_rule(law["chi2_dof0"].to_list(), 0) == "reproduced"
    saturating = vib.f2_fits(_transitions([7.4, 9.9, 11.8, 11.9]))
    assert saturating["chi2_dof0"][0] > 100
    assert vib.v5_rule(saturating["chi2_dof0"].to_list(), 0) == "not reproduced"
    assert vib.v5_rule([200.0, 1.0], 0) == "partly"
    # one seed (no errors) or two restitutions: no fit
    assert vib.f2_fits(_transitions([7.4, 9.9, 11.8, 11.9], sem=np.nan)).height == 0
    assert vib.f2_fits(_transitions([7.4, 9.9], e=(0.5, 0.7))).height == 0


def _docs_outputs() -> dict[str, Path]:
    """The standard tasks mapped onto the page's scan directories (one directory may hold several
    tasks' curves: the study reads each directory once)."""
    out = {}
    for t in vib.tasks("standard"):
        n = t.name.split("/", 1)[1]
        kind, _, rest = n.partition("-")
        if kind == "bed":
            group = rest.split("-")[0]
            d = DOCS / ("stiff-" + group[len("stiff"):] if group.startswith("stiff") else group)
        elif kind == "vane":
            d = DOCS / "vane"
        elif kind == "force":
            d = DOCS / "force" / rest
        else:
            d = DOCS / "vibrated_fault" / rest
        out[t.name] = d
    return out


@pytest.mark.skipif(not (DOCS / "review" / "scan.parquet").is_file(), reason="docs/results data not present")
def test_the_pages_data_give_the_pages_verdicts(tmp_path):
    outputs = _docs_outputs()
    assert all(p.is_dir() for p in outputs.values()), [n for n, p in outputs.items() if not p.is_dir()]
    got = {v.claim: v for v in vib.verdicts(Context(tmp_path, "standard", "vibration", outputs))}
    assert {c: v.verdict for c, v in got.items()} == {"V1": "partly", "V2": "partly", "V3": "reproduced",
                                                       "V4": "partly", "V5": "not reproduced"}
    assert "3.8 × the literal f2" in got["V2"].summary
    assert all(v.figures and (tmp_path / v.figures[0].png).is_file() for v in got.values())


def test_every_task_is_a_valid_command_line():
    from granfault.cli.main import build_parser

    parser = build_parser()
    for level in ("quick", "standard", "full"):
        for t in vib.tasks(level):
            cmd = ["vibrated-fault", "scan"] if t.name.startswith("vibration/fault-") else ["bed", "scan"]
            assert t.params["words"] == cmd
            parser.parse_args([*cmd, *t.params["args"], "--out", "x", "--threads", "1", "--quiet"])
