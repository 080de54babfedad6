"""Work-precision studies and the stability matrix (small subsets; the full runs are CLI jobs)."""

import time
from dataclasses import replace

import numpy as np
import polars as pl
import pytest
from conftest import lattice

import granfault as gf
from granfault import guard
from granfault.accuracy import integrator as accuracy
from granfault.accuracy import stability
from granfault.accuracy.integrator import _packing


def test_collision_error_falls_with_resolution():
    both = accuracy.collisions([7, 14, 50], phases=8)
    t = both.filter(pl.col("scheme") == "verlet")
    spread = t["e_spread"].to_numpy()
    assert spread[0] > spread[1] > spread[2]
    # velocity Verlet at t_c/dt = 14: e within ±3.5 % over onset phases (measured 3.0 %), t_c within 1.5 %
    assert t["e_max_error"][1] < 0.035 and abs(t["tc_mean_error"][1]) < 0.015
    # averaging over the onset phase cancels most of the error: the mean is below the spread
    assert abs(t["e_mean_error"][1]) < t["e_spread"][1]
    assert (t["wall_per_collision"] > 0).all()
    # the onset scheme removes most of the onset-phase spread: over 64 phases (enough to sample
    # the band of ambiguous contact ends) at t_c/dt = 14, 0.18 of Verlet's (2.0e-3 against 1.16e-2)
    fine = accuracy.collisions([14], phases=64)
    v, o = (fine.filter(pl.col("scheme") == s)["e_spread"][0] for s in ("verlet", "onset"))
    assert o < 0.3 * v


def test_equal_error_ratio_reads_the_curves():
    t = pl.DataFrame({"scheme": ["verlet"] * 3 + ["onset"] * 3, "steps_per_contact": [5.0, 10.0, 20.0] * 2,
                      "err": [1e-1, 1e-2, 1e-3, 1e-2, 1e-4, 1e-6], "wall": [1.0, 2.0, 4.0] * 2})
    # onset reaches 1e-2 at t_c/dt = 5, where it costs half of Verlet's at 10
    ratio, relation = accuracy.equal_error_ratio(t, "err", "wall")
    assert ratio == pytest.approx(0.5) and relation == "="
    # better everywhere: bounded by its cheapest point
    better = t.with_columns(pl.when(pl.col("scheme") == "onset").then(pl.col("err") * 1e-3).otherwise(pl.col("err")))
    assert accuracy.equal_error_ratio(better, "err", "wall") == (pytest.approx(0.5), "<=")
    # an onset curve that never comes down to Verlet's error gives no ratio
    worse = t.with_columns(pl.when(pl.col("scheme") == "onset").then(pl.col("err") * 1e5).otherwise(pl.col("err")))
    assert np.isnan(accuracy.equal_error_ratio(worse, "err", "wall")[0])


def test_step_cost_alternates_the_schemes():
    c = accuracy.step_cost(n_side=3, steps=50, rounds=3)
    assert c["scheme"].to_list() == list(gf.SCHEMES) and (c["wall_per_step"] > 0).all() and c["ratio"][0] == 1.0


def test_elastic_packing_energy_error_shrinks_with_dt():
    d = accuracy.elastic_drift([7, 20], t_end=2.0, n_side=4, schemes=("verlet",))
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


FAST = replace(stability.BASE, compress_time=6.0, thermalize_time=2.0, relax_time=2.0)


@pytest.mark.parametrize("cell, status, words", [
    ({"kn": 2e5}, "stable", ""),
    ({"restitution": 0.001}, "stable", ""),
    ({"mu": 100.0}, "stable", ""),
    ({"mu": 100.0, "restitution": 1.0}, "unstable", "lost without being booked"),
    ({"pressure": 100.0, "kn": 200.0}, "refused", "pressure"),
    ({"vibration": 2.0}, "refused", "frequency"),
    ({"steps": 4.0}, "refused", "dt"),
    ({"scene": "packing", "steps": 2.5, "kn": 2e3}, "unstable", "energy books do not close"),
    ({"scene": "packing", "steps": 1.1, "kn": 2e3}, "unstable", "overlap"),
])
def test_stability_cells_end_stable_refused_or_stopped_with_the_limit_named(cell, status, words):
    row = stability.run_cell(cell, until=2.0, base=FAST)
    assert row["status"] == status, row["reason"]
    assert words in row["reason"]
    if status == "refused":
        assert row["limit"] and "invalid parameter" in row["reason"]
    if status == "unstable":
        assert row["guard_step"] >= 0 and row["guard_particle"] >= 0 and row["guard_reason"]
    if status == "stable":
        assert abs(row["energy_residual_relative"]) < guard.ENERGY_RESIDUAL_LIMIT


def test_quick_stability_matrix_has_no_defect_and_every_status():
    table = stability.matrix(stability.cells(quick=True), until=2.0, base=FAST)
    assert stability.defects(table).height == 0, stability.defects(table).select("label", "reason").rows()
    assert set(table["status"]) == {"stable", "refused", "unstable"}
    assert "energy" in set(table["guard_reason"])
    stable = table.filter(pl.col("status") == "stable")
    assert stable["energy_residual_relative"].is_finite().all() and stable["max_overlap"].is_finite().all()
    text = stability.render(table)
    assert "stable: " in text and "defect: 0" in text and "<details>" in text and "kn=100" in text


def test_stability_calls_a_silent_blow_up_a_defect(monkeypatch):
    # the classification itself must be able to fail: with the package's guard off, the same
    # under-resolved packing finishes with its books off by more than the bound, a defect
    monkeypatch.setattr(gf.System, "energy_guard", None)
    row = stability.run_cell({"scene": "packing", "steps": 2.5, "kn": 2e3}, until=2.0)
    assert row["status"] == "defect" and "not flagged" in row["reason"]


def _blowing_up(dt: float) -> gf.System:
    return _packing(dt=dt)  # min_contact_steps=1: the engine's refusal below 5 steps is lowered


def test_energy_blow_up_is_flagged_by_the_package_not_silent():
    sim = _blowing_up(0.02)  # 2.5 steps per contact: energy grows, overlaps stay under the guard for a while
    with pytest.raises(gf.InstabilityError) as info:
        sim.run(until=10.0)
    err = info.value
    assert err.reason == "energy" and err.step > 0 and 0 <= err.particle < sim.n_particles
    assert "energy books do not close" in str(err) and "reduce dt" in str(err) and "limit 0.5" in str(err)
    assert sim.step == err.step  # left at the step of detection
    # without the guard the same run goes on with its books off by more than the bound
    quiet = _blowing_up(0.02)
    quiet.energy_guard = None
    quiet.run(until=err.step * 0.02 + 1e-9)
    books = quiet.energy_books()
    assert abs(books.residual) > 0.5 * books.scale


def test_the_findings_case_is_stopped_not_warned():
    # issue 23: min_contact_steps=1 with dt = 0.045 (1.1 steps per contact) only warned
    with pytest.raises(gf.InstabilityError) as info:
        _blowing_up(0.045).run(until=5.0)
    assert info.value.step is not None and info.value.particle is not None


def test_energy_guard_checks_run_many_and_steps_and_leaves_the_bits_alone():
    a, b = _blowing_up(5e-3), _blowing_up(5e-3)
    b.energy_guard = None
    a.run(until=3.7)
    b.run(until=3.7)
    assert a.step == b.step and a.to_bytes() == b.to_bytes()
    with pytest.raises(gf.InstabilityError, match="energy"):
        _blowing_up(0.02).steps(1000)
    sims = [_blowing_up(0.02), _blowing_up(5e-3)]
    with pytest.raises(gf.InstabilityError, match="energy"):
        gf.run_many(sims, until=2.0)  # past the bound at t = 2, before the overlaps pass the guard (t = 3)


@pytest.mark.parametrize("value", ["-1", "nan", "inf", "0"])
def test_stability_cli_refuses_a_nonsense_until(tmp_path, capsys, value):
    from granfault.cli.main import main

    out = tmp_path / "out"
    with pytest.raises(SystemExit) as stop:  # refused by the parser, before any work
        main(["stability", "--quick", "--out", str(out), f"--until={value}"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "`--until`" in err and ("must be > 0" in err or "must be a finite number" in err), err
    assert not out.exists()


def test_stability_cli_refuses_nonsense_workers_and_wall_limit(tmp_path, capsys):
    from granfault.cli.main import main

    for bad in (["--workers", "0"], ["--wall-limit", "-3"]):
        with pytest.raises(SystemExit) as stop:
            main(["stability", "--quick", "--out", str(tmp_path / "a"), *bad])
        assert stop.value.code == 2
        assert f"`{bad[0]}`" in capsys.readouterr().err
    assert not (tmp_path / "a").exists()
    with pytest.raises(gf.InvalidParameterError, match="until"):
        stability.matrix([{"kn": 200.0}], until=float("nan"))


def test_a_cell_past_its_wall_bound_is_a_defect_not_a_hang():
    t0 = time.perf_counter()
    row = stability.run_cell({"kn": 2e5, "width": 20.0}, until=3.0, wall_limit=0.2)
    assert time.perf_counter() - t0 < 5.0  # stopped inside the preparation, not after it
    assert row["status"] == "defect" and "wall-time bound" in row["reason"], row["reason"]
