"""Tests of the single-block models A, B, C (issue 7): physics, accuracy, tables, CLI, bad input."""

from __future__ import annotations

import argparse
import math

import numpy as np
import polars as pl
import pytest

from granfault import _core
from granfault.block import (
    BlockParams,
    PhaseProtocol,
    detachment_amplitude,
    gamma_n_for_restitution,
    phase_diagram,
    recovery_frequency,
    reentrant_amplitudes,
    simulate,
    stick_slip_reference,
    unloading_amplitude,
    work_precision,
)
from granfault.block.cli import register_cli
from granfault.errors import InvalidParameterError
from granfault.tables import read_parquet

#: Short protocol for tests: 2 stick-slip cycles of transient, 8 of averaging.
FAST = PhaseProtocol(t_transient=50.0, t_avg=200.0)


def phi_at(model, f, a, **kw):
    pd = phase_diagram(BlockParams(model=model, **kw), [f], [a], protocol=FAST)
    return float(pd.table["phi"][0])


@pytest.mark.parametrize("model", ["A", "B", "C"])
def test_python_defaults_equal_the_native_defaults(model):
    assert BlockParams(model=model).to_dict() == pytest.approx(_core.block_default_params(model))


def test_unvibrated_block_stick_slips_for_slow_drive_and_slides_for_fast_drive():
    # Criterion: v* = mu_s m g / sqrt(m k_t) (= 0.05 at the defaults); the block stops between
    # slips for V_d well below v* and keeps moving at ~V_d (phi -> 0) well above it.
    p = BlockParams(model="A")
    assert p.v_star == pytest.approx(0.05)
    slow = simulate(p.replace(v_d=0.2 * p.v_star), t_end=500.0, t_transient=100.0)
    fast = simulate(p.replace(v_d=4.0 * p.v_star), t_end=300.0, t_transient=100.0)
    assert slow.phi > 3.0 and slow.summary["stuck_fraction"] > 0.5
    assert fast.phi < 0.01 and fast.summary["stuck_fraction"] == 0.0


def test_event_scheme_reproduces_the_exact_stick_slip_cycle():
    p = BlockParams(model="A")
    run = simulate(p, dt=5e-3, t_end=100.0, t_transient=0.0, record_every=100)
    ref = stick_slip_reference(p, run.trajectory["t"].to_numpy())
    assert np.max(np.abs(run.trajectory["x"].to_numpy() - ref["x"].to_numpy())) < 1e-6


def test_reset_rule_sets_f_to_zero_when_kt_f_reaches_mu_s_n():
    p = BlockParams(model="C", amp=0.002, freq=2.0)
    run = simulate(p, dt=2e-3, t_end=60.0, t_transient=0.0, record_every=1, record_events=True)
    ev = run.events.filter(pl.col("kind") == "reset")
    assert ev.height > 50
    gap = np.abs(p.k_t * np.abs(ev["f_before"].to_numpy()) - p.mu_s * ev["normal"].to_numpy())
    assert gap.max() < 1e-8
    loaded = run.trajectory.filter(pl.col("mode") == 1)
    assert (p.k_t * loaded["f_shear"].abs() <= p.mu_s * loaded["normal"] + 1e-9).all()
    assert (run.trajectory.filter(pl.col("mode") != 1)["f_shear"] == 0.0).all()


@pytest.mark.parametrize("f", [0.3, 1.0])
def test_model_a_lifts_off_where_a_omega_squared_crosses_g(f):
    p = BlockParams(model="A", freq=f)
    ac = float(detachment_amplitude(f, p.g))
    below = simulate(p.replace(amp=0.95 * ac), dt=1e-3, t_end=40.0, t_transient=10.0)
    above = simulate(p.replace(amp=1.05 * ac), dt=1e-3, t_end=40.0, t_transient=10.0)
    assert below.summary["n_liftoffs"] == 0 and below.summary["flight_fraction"] == 0.0
    assert above.summary["n_liftoffs"] > 0 and above.summary["flight_fraction"] > 0.0


def test_model_a_boundary_follows_the_detachment_line():
    # Below the contact resonance (f < sqrt(k_n/m)/2pi = 5) the phase changes within a factor 3
    # of A = g/(2 pi f)^2: stick-slip at A_c/3, sliding at 3 A_c.
    freqs = np.array([0.2, 0.5, 1.0])
    ac = detachment_amplitude(freqs)
    for f, a in zip(freqs, ac):
        assert phi_at("A", f, a / 3.0) >= 1.0, f"stick-slip expected at f={f}, A={a / 3:.3g}"
        assert phi_at("A", f, 3.0 * a) < 1.0, f"sliding expected at f={f}, A={3 * a:.3g}"


def test_model_b_barely_depends_on_vibration():
    # The tangential pull of gravity over the bumps (Prandtl-Tomlinson number ~2) keeps B in
    # stick-slip whether or not the block is detached; A slides at the same (f, A).
    pts = [(0.5, 0.5), (2.0, 0.05), (20.0, 0.01)]
    phi0 = phi_at("B", 1.0, 0.0)
    for f, a in pts:
        assert a > detachment_amplitude(f)
        phib = phi_at("B", f, a)
        assert phib > 1.0 and phib > 0.25 * phi0, (f, a, phib, phi0)
        assert phi_at("A", f, a) < 0.2


def test_model_c_reenters_stick_slip_at_high_frequency():
    # At A = 1e-4: stick-slip at f = 1 (below the detachment line), sliding at f = 5 (above it),
    # stick-slip again at f = 25 although A (2 pi f)^2 = 2.5 g: the plate moves too fast for the
    # block to follow and can no longer unload the contact (see theory.unloading_amplitude).
    a = 1e-4
    pd = phase_diagram(BlockParams(model="C"), [1.0, 5.0, 25.0], [a], protocol=FAST)
    phases = pd.table.sort("freq")["phase"].to_list()
    assert phases == ["stick-slip", "sliding", "stick-slip"]
    assert a * (2 * math.pi * 25.0) ** 2 > 2.0
    assert reentrant_amplitudes(pd.table) == [a]
    assert unloading_amplitude(25.0) > a > detachment_amplitude(25.0)
    # The recovery lies above the frequency where the unloading line crosses the detachment line.
    assert 5.0 < recovery_frequency() < 25.0


def test_phase_diagram_table_is_deterministic_and_carries_metadata(tmp_path):
    p = BlockParams(model="C")
    proto1 = PhaseProtocol(t_transient=5.0, t_avg=20.0, threads=1)
    proto2 = PhaseProtocol(t_transient=5.0, t_avg=20.0, threads=2)
    d1 = phase_diagram(p, [0.5, 5.0], [1e-3, 0.1], protocol=proto1)
    d2 = phase_diagram(p, [0.5, 5.0], [1e-3, 0.1], protocol=proto2)
    assert d1.table.equals(d2.table)
    # on the sweep executor's worker processes (one column each) and on Dask: the same table
    d3 = phase_diagram(p, [0.5, 5.0], [1e-3, 0.1], protocol=proto1, workers=2)
    assert d3.table.equals(d1.table)
    distributed = pytest.importorskip("distributed")
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
        assert phase_diagram(p, [0.5, 5.0], [1e-3, 0.1], protocol=proto1, client=client).table.equals(d1.table)
    path = d1.write(tmp_path / "pd.parquet")
    df, meta = read_parquet(path)
    assert df.equals(d1.table)
    assert meta["kind"] == "block_phase_diagram"
    assert meta["params"]["model"] == "C" and meta["protocol"]["t_avg"] == 20.0
    assert set(df["phase"].unique()) <= {"stick-slip", "sliding"}


def test_work_precision_event_scheme_beats_fixed_steps():
    table, meta = work_precision(cases=("stick_slip", "bouncing"), dts=(1e-2, 5e-3), repeats=1)
    for case in ("stick_slip", "bouncing"):
        t = table.filter(pl.col("case") == case)
        ev = t.filter(pl.col("scheme") == "event_rk4").sort("dt")["error"].to_numpy()
        fx = t.filter(pl.col("scheme") == "fixed_rk4").sort("dt")["error"].to_numpy()
        assert np.all(ev * 100 < fx), (case, ev, fx)
        assert ev[1] / ev[0] > 8.0  # dt 1e-2 -> 5e-3 gains > 2^3
    assert meta["cases"]["bouncing"]["reference"] == "piecewise-analytic"


@pytest.mark.parametrize(
    "kwargs, name",
    [({"amp": -1.0}, "amp"), ({"freq": 0.0}, "freq"), ({"freq": -2.0}, "freq"), ({"g": -1.0}, "g"),
     ({"mu_s": -0.1}, "mu_s"), ({"k_n": float("nan")}, "k_n"), ({"v_d": 0.0}, "v_d"),
     ({"amp_x": 0.1}, "amp_x"), ({"model": "D"}, "model"), ({"plate_tangential": "on"}, "plate_tangential")],
)
def test_bad_parameters_are_refused_naming_the_parameter(kwargs, name):
    with pytest.raises(InvalidParameterError, match=f"`{name}`"):
        BlockParams(**kwargs)


def test_bad_run_settings_are_refused():
    p = BlockParams()
    for kw, name in (({"dt": 0.0}, "dt"), ({"dt": -1e-3}, "dt"), ({"t_end": 0.0}, "t_end"),
                     ({"t_transient": 600.0}, "t_transient"), ({"scheme": "euler"}, "scheme")):
        with pytest.raises(InvalidParameterError, match=f"`{name}`"):
            simulate(p, **kw)
    with pytest.raises(InvalidParameterError, match="`freqs`"):
        phase_diagram(p, [0.0, 1.0], [0.1], protocol=FAST)
    with pytest.raises(InvalidParameterError, match="`amps`"):
        phase_diagram(p, [1.0], [-0.1], protocol=FAST)
    with pytest.raises(InvalidParameterError, match="`t_avg`"):
        PhaseProtocol(t_avg=0.0)


def test_native_module_refuses_bad_input_with_the_package_error():
    d = BlockParams().to_dict()
    with pytest.raises(InvalidParameterError, match="`dt`"):
        _core.block_run(d, dt=0.0, t_end=1.0)
    with pytest.raises(InvalidParameterError, match="`amp`"):
        _core.block_run({**d, "amp": -1.0}, dt=1e-3, t_end=1.0)
    with pytest.raises(InvalidParameterError, match="`mu_s`"):
        _core.block_phase_diagram({**d, "mu_s": -1.0}, np.array([1.0]), np.array([0.1]))


def _cli(argv):
    parser = argparse.ArgumentParser(prog="granfault")
    register_cli(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_phase_diagram_and_run_write_tables_and_figures(tmp_path, capsys):
    rc = _cli(["block", "phase-diagram", "--model", "C", "--out", str(tmp_path), "--nf", "3", "--na", "3",
               "--f-min", "0.5", "--f-max", "20", "--a-min", "1e-4", "--a-max", "1e-1",
               "--t-transient", "5", "--t-avg", "20"])
    assert rc == 0
    df, meta = read_parquet(tmp_path / "phase_C.parquet")
    assert df.height == 9 and meta["n_freqs"] == 3
    assert (tmp_path / "phase_C.png").stat().st_size > 10_000
    rc = _cli(["block", "run", "--model", "A", "--amp", "0.01", "--out", str(tmp_path),
               "--t-end", "30", "--t-transient", "5", "--set", "v_d=0.05"])
    assert rc == 0
    df, meta = read_parquet(tmp_path / "run_A.parquet")
    assert meta["params"]["v_d"] == 0.05 and "phi" in meta["summary"]
    assert "phi=" in capsys.readouterr().out
    with pytest.raises(InvalidParameterError, match="--set"):
        _cli(["block", "run", "--out", str(tmp_path), "--set", "nonsense=1"])


def test_high_frequency_recovery_sits_above_the_contact_resonance():
    # The block on its contact spring resonates at f0 = sqrt(k_n/m)/2pi; there even a small A
    # unloads the contact (sliding), far above it the block cannot follow the plate and friction
    # returns. Raising k_n 4x moves f0 from 5 to 10: A = 2.5e-5 slides at f = 10 only for the
    # stiffer contact, and stick-slips again at f = 40 for both.
    a = 2.5e-5
    soft = phase_diagram(BlockParams(model="A"), [10.0, 40.0], [a], protocol=FAST).table.sort("freq")
    stiff = phase_diagram(BlockParams(model="A", k_n=4000.0), [10.0, 40.0], [a],
                          protocol=PhaseProtocol(t_transient=50.0, t_avg=200.0, dt_max=1e-3)).table.sort("freq")
    assert soft["phase"].to_list() == ["stick-slip", "stick-slip"]
    assert stiff["phase"].to_list() == ["sliding", "stick-slip"]


# --- issue 27: stiffness, restitution, the alternative reading of C, B against V_d ---------------


def _contact_restitution(k_n, gamma_n, mass=1.0, v0=1.0, steps=20000):
    """e measured by integrating m δ̈ = −k_n δ − γ_n δ̇ (RK4, no gravity) from δ = 0, δ̇ = v0 until
    δ returns to 0 — independent of the closed form."""
    t_c = math.pi / math.sqrt(k_n / mass)
    h = 2.0 * t_c / steps
    y = np.array([0.0, v0])

    def rhs(u):
        return np.array([u[1], (-k_n * u[0] - gamma_n * u[1]) / mass])

    for _ in range(steps):
        k1 = rhs(y)
        k2 = rhs(y + 0.5 * h * k1)
        k3 = rhs(y + 0.5 * h * k2)
        k4 = rhs(y + h * k3)
        nxt = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        if nxt[0] < 0.0:
            return -nxt[1] / v0
        y = nxt
    raise AssertionError("the contact did not end")


def test_gamma_n_rescaling_keeps_the_restitution():
    base = BlockParams(model="A")
    for k_n in (1e4, 1e5):
        stiff = base.with_stiffness(k_n)
        assert stiff.gamma_n == pytest.approx(base.gamma_n * math.sqrt(k_n / base.k_n))
        assert stiff.restitution == pytest.approx(base.restitution, rel=1e-12)
        measured = _contact_restitution(stiff.k_n, stiff.gamma_n)
        assert measured == pytest.approx(base.restitution, abs=2e-3)
    assert _contact_restitution(base.k_n, base.gamma_n) == pytest.approx(0.6047, abs=2e-3)
    assert gamma_n_for_restitution(base.restitution, k_n=1e5) == pytest.approx(100.0, rel=1e-12)
    # Keeping γ_n instead would make the stiff contact nearly elastic.
    assert _contact_restitution(1e5, base.gamma_n) > 0.9


def test_model_a_at_kn_1e5_slides_above_the_line_between_f_2_and_20():
    # f0 = sqrt(k_n/m)/2pi = 50 at k_n = 1e5: f = 2..20 is below the contact resonance, the plate
    # unloads the block wherever A (2 pi f)^2 > g, and A slides above the line. At k_n = 1e3
    # (f0 = 5) the same (f, A) at f = 20 lies above the resonance and stick-slips (re-entrance).
    stiff = BlockParams(model="A").with_stiffness(1e5)
    proto = PhaseProtocol(t_transient=50.0, t_avg=200.0, dt_max=2e-4)
    for f in (2.0, 5.0, 10.0, 20.0):
        ac = float(detachment_amplitude(f))
        phis = phase_diagram(stiff, [f], [1.5 * ac, 5.0 * ac, 30.0 * ac], protocol=proto).table["phi"]
        assert (phis < 1.0).all(), (f, phis.to_list())
    soft = phi_at("A", 20.0, 1.5 * float(detachment_amplitude(20.0)))
    assert soft >= 1.0


@pytest.mark.parametrize("reading", ["friction", "friction+drag"])
def test_plate_tangential_reduces_to_the_printed_equations_without_slope_or_vibration(reading):
    cases = [BlockParams(model="A", amp=0.01, freq=3.0),            # sin α = 0
             BlockParams(model="C", amp_x=0.0, amp=0.01, freq=3.0),  # flat plate
             BlockParams(model="C", amp=0.0)]                        # no vibration
    for p in cases:
        printed = simulate(p, t_end=60.0, t_transient=10.0, record_every=500)
        alt = simulate(p.replace(plate_tangential=reading), t_end=60.0, t_transient=10.0, record_every=500)
        assert alt.summary == printed.summary
        assert alt.trajectory.equals(printed.trajectory)
    # With a slope and a vibration the reading changes the run.
    p = BlockParams(model="C", amp=1e-3, freq=20.0)
    assert simulate(p, t_end=60.0, t_transient=10.0).phi != simulate(
        p.replace(plate_tangential=reading), t_end=60.0, t_transient=10.0).phi


@pytest.mark.parametrize("reading", ["friction", "friction+drag"])
def test_plate_tangential_slips_f_with_the_surface_velocity(reading):
    # While the block is stuck on a vibrating slope, F = x' − Z sin α: the surface slides under
    # it. In the printed reading F = x' (F integrates ẋ').
    p = BlockParams(model="C", amp=2e-4, freq=5.0, plate_tangential=reading, v_d=0.002)
    run = simulate(p, dt=1e-3, t_end=3.0, t_transient=0.0, record_every=1)
    tr = run.trajectory
    slope = p.amp_x * p.k_x * np.cos(p.k_x * tr["x"].to_numpy())
    sin_a = slope / np.sqrt(1 + slope**2)
    z = p.amp * np.sin(2 * math.pi * p.freq * tr["t"].to_numpy())
    expected = tr["x"].to_numpy() - z * sin_a
    assert run.summary["n_resets"] == 0 and (tr["mode"] == 1).all()
    assert np.max(np.abs(tr["f_shear"].to_numpy() - expected)) < 1e-3 * p.amp
    assert np.ptp(tr["f_shear"].to_numpy()) > 0.5 * p.amp * sin_a.max()
    printed = simulate(p.replace(plate_tangential="off"), dt=1e-3, t_end=3.0, t_transient=0.0, record_every=1)
    assert np.max(np.abs(printed.trajectory["f_shear"].to_numpy() - printed.trajectory["x"].to_numpy())) < 1e-12


def test_model_b_phase_changes_with_the_drive_velocity_not_with_the_vibration():
    # B stick-slips at V_d = 0.01 and slides at V_d = 1, with or without a vibration that
    # detaches the block (f = 2, A = 0.05: 7.9 g).
    from granfault.block.scan import velocity_scan

    scan = velocity_scan(BlockParams(model="B"), [0.01, 1.0], [(1.0, 0.0), (2.0, 0.05)],
                         protocol=PhaseProtocol(t_transient=20.0, t_avg=100.0), travel=3.0)
    t = scan.table.sort(["amp", "v_d"])
    assert t["phase"].to_list() == ["stick-slip", "sliding", "stick-slip", "sliding"]
    phi = t["phi"].to_numpy()
    assert phi[0] > 10 * phi[1] and phi[2] > 10 * phi[3]
    assert t.filter(pl.col("amp") > 0)["flight_fraction"].min() > 0.5


def test_cli_kn_rescales_gamma_n_and_the_time_step(tmp_path, capsys):
    rc = _cli(["block", "phase-diagram", "--model", "A", "--kn", "1e5", "--out", str(tmp_path), "--nf", "2",
               "--na", "2", "--f-min", "2", "--f-max", "20", "--a-min", "1e-5", "--a-max", "1e-2",
               "--t-transient", "5", "--t-avg", "10", "--tag", "stiff"])
    assert rc == 0
    df, meta = read_parquet(tmp_path / "phase_A_stiff.parquet")
    assert meta["params"]["k_n"] == 1e5 and meta["params"]["gamma_n"] == pytest.approx(100.0)
    assert meta["protocol"]["dt_max"] == pytest.approx(2e-4)
    assert "e=0.6047" in capsys.readouterr().out
    path = str(tmp_path / "phase_A_stiff.parquet")
    assert _cli(["block", "compare", path, path]) == 0
    assert "4 common points, 0 with different phases" in capsys.readouterr().out
    rc = _cli(["block", "velocity-scan", "--model", "B", "--out", str(tmp_path), "--nv", "2", "--vd-min", "0.1",
               "--vd-max", "1", "--vib", "2:0.05", "--travel", "1", "--t-transient", "2", "--t-avg", "5"])
    assert rc == 0
    df, meta = read_parquet(tmp_path / "vscan_B.parquet")
    assert df.height == 4 and meta["kind"] == "block_velocity_scan"
    with pytest.raises(InvalidParameterError, match="--vib"):
        _cli(["block", "velocity-scan", "--out", str(tmp_path), "--vib", "2"])


def test_cli_output_into_a_closed_pipe_stops_quietly(tmp_path, monkeypatch):
    # `granfault block compare ... | head`: once the reader has gone, the command exits with 141
    # (128 + SIGPIPE) instead of a BrokenPipeError traceback
    import os
    import sys

    from granfault.cli import main

    proto = PhaseProtocol(t_transient=1.0, t_avg=2.0, threads=1)
    table = phase_diagram(BlockParams(model="A"), [0.5, 5.0], [1e-3, 0.1], protocol=proto).write(tmp_path / "a.parquet")
    read_end, write_end = os.pipe()
    os.close(read_end)
    closed = os.fdopen(write_end, "w", buffering=1)
    monkeypatch.setattr(sys, "stdout", closed)
    try:
        assert main(["block", "compare", str(table), str(table)]) == 141
    finally:
        monkeypatch.undo()
        closed.close()
