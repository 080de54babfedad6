"""Work-precision studies and the stability matrix (small subsets; the full runs are CLI jobs)."""

from dataclasses import replace

import numpy as np
import pytest
from conftest import lattice

import granfault as gf
from granfault.accuracy import integrator as accuracy
from granfault.accuracy import stability


def test_collision_error_falls_with_resolution():
    t = accuracy.collisions([7, 14, 50], phases=8)
    spread = t["e_spread"].to_numpy()
    assert spread[0] > spread[1] > spread[2]
    # velocity Verlet at t_c/dt = 14: e within ±3.5 % over onset phases (measured 3.0 %), t_c within 1.5 %
    assert t["e_max_error"][1] < 0.035 and abs(t["tc_mean_error"][1]) < 0.015
    # averaging over the onset phase cancels most of the error: the mean is below the spread
    assert abs(t["e_mean_error"][1]) < t["e_spread"][1]
    assert (t["wall_per_collision"] > 0).all()


def test_elastic_packing_energy_error_shrinks_with_dt():
    d = accuracy.elastic_drift([7, 20], t_end=2.0, n_side=4)
    err = d["max_error"].to_numpy()
    assert err[1] < err[0] / 3 and err[1] < 5e-3


def test_clone_divergence_starts_at_the_nudge():
    div = accuracy.divergence(nudge=1e-12, until=3.0, every=1.0,
                              fault=dict(lx=5.0, ly=5.0, width=3.0, compress_time=10.0, thermalize_time=5.0,
                                         relax_time=5.0))
    rms = div["rms_separation"].to_numpy()
    assert 0 < rms[0] < 1e-9 and rms[-1] >= rms[0]


def test_stiff_system_runs_with_automatic_dt_and_conserves_momentum():
    pos = lattice(4)
    rng = np.random.default_rng(0)
    sim = gf.System(pos, lx=4.8, ly=4.8, velocities=rng.normal(0, 1, pos.shape), grain_grain=gf.Contact(kn=2e5))
    assert sim.contact_scales()[0].steps_per_contact == pytest.approx(10.0)
    p0 = sim.momentum()
    sim.run(until=0.5)
    assert np.allclose(sim.momentum(), p0, atol=1e-11)


FAST = replace(stability.BASE, compress_time=10.0, thermalize_time=5.0, relax_time=5.0)


@pytest.mark.parametrize("cell, status, words", [
    ({"kn": 2e5}, "stable", ""),
    ({"restitution": 0.05}, "stable", ""),
    ({"mu": 10.0, "restitution": 1.0}, "stable", ""),
    ({"pressure": 100.0, "kn": 200.0}, "refused", "pressure"),
    ({"vibration": 2.0}, "refused", "frequency"),
])
def test_stability_cells_are_stable_or_refused_with_the_limit_named(cell, status, words):
    row = stability.run_cell(cell, until=2.0)
    assert row["status"] == status, row["reason"]
    assert words in row["reason"]


def test_stability_render_lists_every_cell():
    rows = [stability.run_cell(c, until=1.0, base=FAST) for c in ({"kn": 200.0}, {"vibration": 2.0})]
    import polars as pl
    text = stability.render(pl.DataFrame(rows))
    assert "kn=200" in text and "refused" in text and "Totals" in text
