"""The fault study's verdicts (F1–F5) on synthetic catalogues whose answer is known."""

import matplotlib.pyplot as plt
import numpy as np
import polars as pl
import pytest

from granfault.reproduce.plan import Context, FigureRef
from granfault.reproduce.studies import fault


def catalogue(rng, *, n_large=60, n_micro=15, period=600.0, jitter=0.1, large_median=5.7, small=5):
    """Complete slips: large ones log-normal around ``large_median`` every ``period`` (± jitter ×
    period), microslips between them (``small`` of them below 0.1 d)."""
    t_large = np.cumsum(period * (1 + jitter * rng.standard_normal(n_large)))
    sizes = np.exp(rng.normal(np.log(large_median), 0.4, n_large))
    micro = np.concatenate([rng.uniform(0.05, 0.099, small), rng.uniform(0.1, 0.5, n_micro - small)])
    t_micro = rng.uniform(0, t_large[-1], n_micro)
    t = np.concatenate([t_large, t_micro])
    s = np.concatenate([sizes, micro])
    order = np.argsort(t)
    t, s = t[order], s[order]
    return pl.DataFrame({"t_start": t, "t_end": t + 5.0, "size": s, "stress_drop": 0.01 * s,
                         "complete": [True] * len(t), "kind": ["large" if x >= 0.5 else "micro" for x in s]})


@pytest.fixture
def patched(monkeypatch, tmp_path):
    """The study's I/O replaced: each task name gets the catalogue `cats[name]`."""
    cats: dict[str, pl.DataFrame] = {}
    monkeypatch.setattr(fault, "_catalogue", lambda ctx, name: cats[name])
    monkeypatch.setattr(fault, "_run_info", lambda ctx, name: {"until": float(cats[name]["t_end"].max()) + 10})
    monkeypatch.setattr(fault, "_series", lambda ctx, name: pl.DataFrame({"t": [0.0, 1.0], "plate_x": [0.0, 1.0]}))
    monkeypatch.setattr(fault, "N_BOOTSTRAP", 100)  # errors to ~10 %: enough for these clear-cut cases

    def no_png(self, fig, name, table, caption, metadata=None):  # Context.figure is tested on its own
        plt.close(fig)
        return FigureRef(name, name, caption)

    monkeypatch.setattr(Context, "figure", no_png)
    return cats, Context(tmp_path, "standard", "fault", {})


def fill(cats, rng, **changes):
    """Default catalogues for every standard task; ``changes`` maps a variant to catalogue options."""
    for s in (1, 2):
        cats[f"fault/seed{s}"] = catalogue(rng)
    for name in fault.VARIANTS:
        cats[f"fault/{name}"] = catalogue(rng, **changes.get(name, {}))


def by_claim(ctx):
    return {v.claim: v for v in fault.verdicts(ctx)}


def test_periodic_stick_slip_with_small_slips_is_f1_reproduced(patched):
    cats, ctx = patched
    fill(cats, np.random.default_rng(1))
    v = by_claim(ctx)["F1"]
    assert v.verdict == "reproduced", v.summary
    assert "nearly periodic" in v.summary


def test_irregular_large_slips_are_f1_partly(patched):
    cats, ctx = patched
    rng = np.random.default_rng(2)
    fill(cats, rng)
    cats["fault/seed1"] = catalogue(rng, jitter=0.4)
    cats["fault/seed2"] = catalogue(rng, jitter=0.4)
    v = by_claim(ctx)["F1"]
    assert v.verdict == "partly" and "not nearly periodic" in v.summary, v.summary


def test_a_frictionless_gouge_with_half_the_bump_is_f5_not_reproduced(patched):
    cats, ctx = patched
    fill(cats, np.random.default_rng(3), mu0={"large_median": 2.6})
    v = by_claim(ctx)["F5"]
    assert v.verdict == "not reproduced", v.summary


def test_the_same_statistics_without_friction_are_f5_reproduced(patched):
    cats, ctx = patched
    fill(cats, np.random.default_rng(4))
    assert by_claim(ctx)["F5"].verdict == "reproduced"


def test_stiff_drive_keeping_its_large_slips_is_f4_not_reproduced(patched):
    cats, ctx = patched
    fill(cats, np.random.default_rng(5), kd3={"large_median": 2.3})
    v = by_claim(ctx)["F4"]
    assert v.verdict == "not reproduced" and "no gouge not attempted" in v.summary


def test_vanishing_large_slips_are_f4_partly(patched):
    cats, ctx = patched
    fill(cats, np.random.default_rng(6), kd3={"n_large": 10, "n_micro": 90, "period": 100})
    assert by_claim(ctx)["F4"].verdict == "partly"


def test_a_bump_following_k_d_and_collapsing_on_the_area_is_f3_reproduced(patched):
    cats, ctx = patched
    fill(cats, np.random.default_rng(7), **{"kd0.3": {"large_median": 5.7 / 0.3}, "kd3": {"large_median": 1.9}})
    v = by_claim(ctx)["F3"]
    assert v.verdict == "reproduced", v.summary
    assert v.numbers[0].value == pytest.approx(-1, abs=0.15)


def test_a_bump_that_ignores_k_d_and_size_is_f3_not_reproduced(patched):
    cats, ctx = patched
    fill(cats, np.random.default_rng(8), **{"l14-kd2": {"large_median": 2.0}, "l20-kd4": {"large_median": 9.0}})
    assert by_claim(ctx)["F3"].verdict == "not reproduced"


def test_quick_level_has_no_varied_sets(patched):
    cats, ctx = patched
    ctx.level = "quick"
    fill(cats, np.random.default_rng(9))
    v = by_claim(ctx)
    assert {v[c].verdict for c in ("F3", "F4", "F5")} == {"undecided"}
    assert "run --level standard" in v["F5"].summary
