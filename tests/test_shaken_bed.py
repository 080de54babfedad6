"""The shaken bed with probe (review §3c): lift-off, jamming, torque and energy balance, bad input."""

import math

import numpy as np
import pytest

import granfault as gf
from granfault.vibration.bed import BedParams, ShakenBed, single_grain_on_plate
from granfault.vibration.theory import f1_detachment, liftoff_gamma


@pytest.fixture(scope="module")
def cross_bed():
    """The default bed (170 grains, lid at φ = 0.50, μ = 0.2, cross probe, F = 20), prepared once;
    clone before running."""
    return ShakenBed(seed=0)


@pytest.fixture(scope="module")
def vane_bed():
    """The default vane bed: settled, then 20 time units under the default torque τ = 15."""
    return ShakenBed(seed=0, probe="vane")


def _lost_contact(gamma: float, f: float = 1.0, g: float = 1.0) -> bool:
    """Whether a grain on the plate ever loses contact between t = 5 and 10 (after the start-up)."""
    a = gamma * g / (2 * math.pi * f) ** 2
    sim = single_grain_on_plate(amplitude=a, frequency=f, gravity=g, dt=1e-3)
    sim.run(until=5.0)  # the start-up transient decays as exp(-γ_n t/2), γ_n ≈ 6.3: e^-16 by t = 5
    sim.record(["contacts_gb"], every=1)
    sim.run(until=10.0)
    return bool(sim.recorded()["contacts_gb"].min() == 0)


def test_single_grain_lifts_off_when_the_plate_acceleration_exceeds_g():
    # Rigid theory: lift-off at Γ = A(2πf)²/g = 1. With k_n = 2000 (e = 0.8) the contact is a
    # driven damped oscillator: the overlap reaches 0 at Γ_c = |1 − ω²/ω₀² + iγω/ω₀²| = 0.9805
    # for f = 1, i.e. the threshold shifts 2.0 % below 1. Tolerance ±1 % of Γ_c: twice the
    # threshold's measured offset (< 0.5 %, from the bisection in the note) and half the shift,
    # so the test tells the soft threshold from the rigid one.
    gc = liftoff_gamma(1.0, kn=2000.0, restitution=0.8)
    assert gc == pytest.approx(0.9805, abs=1e-4)
    assert not _lost_contact(0.99 * gc)
    assert _lost_contact(1.01 * gc)
    assert _lost_contact(0.99)  # below the rigid threshold, above the soft one
    assert not _lost_contact(0.95)


def test_probe_stays_jammed_below_a_threshold_force(cross_bed):
    # Without vibration the bed is a static packing: the default F = 20 m g (below the yield,
    # measured between 50 and 60 m g on seeds 0–2) leaves the probe at rest (|v| < 1e-3 d per
    # unit time, i.e. < 0.05 d over the window); F = 100 m g (well above) drags it at v ≈ 3.
    beds = []
    for force in (20.0, 100.0):
        b = cross_bed.clone()
        b.start(amplitude=0.0, force=force)
        beds.append(b)
    gf.run_many(beds, until=beds[0].time + 10.0, threads=2)
    starts = [b.begin_window() for b in beds]
    gf.run_many(beds, until=beds[0].time + 50.0, threads=2)
    slow, fast = (b.end_window(s) for b, s in zip(beds, starts))
    assert abs(slow["rate"]) < 1e-3
    assert fast["rate"] > 1.0
    # at rest the grains hold the probe: mean contact force balances F (to 1 %)
    assert slow["mean_contact_force_x"] == pytest.approx(-20.0, rel=1e-2)


def test_vane_torque_balance(vane_bed):
    # static: in the unvibrated bed (after the preload) the grains' torque on the vane balances τ
    b = vane_bed.clone()
    b.start(amplitude=0.0)
    b.run(until=b.time + 5.0)
    assert abs(b.body(1).omega) < 1e-2
    # averaged over 200 steps: the vane still creeps and rings a little (|ω| < 1e-2)
    torques = []
    for _ in range(200):
        b.steps(1)
        torques.append(b.body(1).contact_torque_z)
    assert np.mean(torques) == pytest.approx(-15.0, rel=2e-3)
    # dynamic: in the vibrated bed I Δω = ∫ (τ + τ_contact) dt step by step (velocity Verlet:
    # trapezoidal in the torque), to round-off relative to the applied impulse τT
    c = vane_bed.clone()
    c.start(amplitude=0.05, frequency=3 * f1_detachment(0.05, 1.0), torque=15.0)
    c.run(until=c.time + 5.0)
    inertia = c.body(1).inertia_z
    assert inertia == pytest.approx(c._inertia())
    w0 = c.body(1).omega
    taus = [c.body(1).contact_torque_z]
    for _ in range(400):
        c.steps(1)
        taus.append(c.body(1).contact_torque_z)
    taus = np.array(taus)
    impulse = c.dt * np.sum(15.0 + 0.5 * (taus[1:] + taus[:-1]))
    assert np.abs(taus).max() > 1.0  # the grains do push on it
    assert inertia * (c.body(1).omega - w0) == pytest.approx(impulse, abs=1e-9 * 15.0 * 400 * c.dt)


def test_energy_bookkeeping_elastic_bed_dissipates_nothing():
    # e_g = e_b = 1, μ = 0: nothing dissipates, so the plate's input goes into the bed's energy:
    # D = P_in − ΔE/T vanishes up to the sampling of P_in at whole steps (< 1 % of P_in)
    b = ShakenBed(restitution=1.0, restitution_bottom=1.0, mu=0.0, probe=None, n_grains=100, seed=2,
                  settle_time=30.0, packing_fraction=None)
    b.start(amplitude=0.05, frequency=2.0)
    m = b.measure(transient=2.0, window=8.0)
    assert m["energy_input_rate"] > 1.0
    assert abs(m["dissipation_rate"]) < 1e-2 * m["energy_input_rate"]
    # with e = 0.8 the same drive is dissipated: D close to P_in in the stationary state
    d = ShakenBed(probe=None, n_grains=100, seed=2, settle_time=30.0)
    d.start(amplitude=0.05, frequency=2.0)
    m = d.measure(transient=10.0, window=10.0)
    assert m["dissipation_rate"] == pytest.approx(m["energy_input_rate"], rel=0.1)


def test_plate_starts_smoothly_and_follows_the_law(cross_bed):
    # the frictional bed carries tangential history, and no spring drive
    assert cross_bed.has_history and cross_bed._sim.history_bytes > 0
    laws = [cross_bed.law(1, ax) for ax in ("x", "y", "z")]
    assert all(law.spring is None for law in laws if isinstance(law, gf.Free))
    b = cross_bed.clone()
    z0, t0 = b.body(0).pos[2], b.time
    f = 1.3
    b.start(amplitude=0.05, frequency=f)
    b.steps(1)
    t = b.time - t0
    assert b.body(0).pos[2] == pytest.approx(z0 + 0.05 * math.sin(2 * math.pi * f * t), abs=1e-12)


@pytest.mark.parametrize("kwargs, name", [
    (dict(amplitude=-0.1), "amplitude"),
    (dict(frequency=-1.0), "frequency"),
    (dict(gravity=-1.0), "gravity"),
    (dict(restitution=0.0), "restitution"),
    (dict(restitution_bottom=1.2), "restitution_bottom"),
    (dict(restitution_probe=0.0), "restitution_probe"),
    (dict(packing_fraction=0.7), "packing_fraction"),     # beyond random close packing
    (dict(packing_fraction=0.6), "packing_fraction"),     # the lid would sit inside the settled bed
    (dict(probe="ball"), "probe"),
    (dict(probe_height=0.5), "probe_height"),     # the cross would cut into the plate
    (dict(probe_height=6.0), "probe_height"),     # sticks out of the settled bed
    (dict(probe_arm=3.0), "probe_arm"),           # touches its own periodic image
])
def test_bad_bed_input_is_refused(kwargs, name):
    with pytest.raises(gf.InvalidParameterError, match=name):
        ShakenBed(settle_time=5.0, **kwargs)


def test_bad_drive_is_refused(cross_bed):
    b = cross_bed.clone()
    with pytest.raises(gf.InvalidParameterError, match="frequency"):
        b.start(amplitude=0.05, frequency=0.0)
    with pytest.raises(gf.InvalidParameterError, match="amplitude"):
        b.start(amplitude=-0.05, frequency=1.0)
    with pytest.raises(gf.InvalidParameterError, match="frequency"):
        single_grain_on_plate(amplitude=0.1, frequency=0.0)
    with pytest.raises(gf.InvalidParameterError, match="gravity"):
        single_grain_on_plate(amplitude=0.1, frequency=1.0, gravity=-1.0)


def test_scan_table_and_dask_backend_match_local():
    # the scan's two backends run the same steps: local run_many and Dask workers restoring
    # System.to_bytes() must give bitwise the same measurement
    from granfault.vibration.scan import ScanSpec, scan_bed, transitions_table

    base = BedParams(n_grains=170, settle_time=30.0, preload_time=5.0)
    spec = ScanSpec(ratios=(0.5, 3.0), amplitudes=(0.05,), seeds=(0,), transient=2.0, window=4.0)
    local = scan_bed(base, spec, workers=2)
    assert set(local.columns) >= {"f", "A", "e_g", "e_b", "v", "v_err", "v_over_vmax", "f_over_f1",
                                  "energy_input_rate", "dissipation_rate"}
    assert local.get_column("f_over_f1").to_list() == pytest.approx([0.5, 3.0])
    assert local.get_column("v_over_vmax").max() == pytest.approx(1.0)
    assert transitions_table(local).height == 1
    distributed = pytest.importorskip("distributed")
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
        remote = scan_bed(base, spec, client=client)
    assert remote.get_column("v").to_list() == local.get_column("v").to_list()
    assert remote.get_column("energy_input_rate").to_list() == local.get_column("energy_input_rate").to_list()


def test_f2_detection_on_a_synthetic_curve():
    # a smooth jam → fluid → recovery curve with known half-levels: v ∝ r(f/f1) (1 − r(f/f2)),
    # r(x) = x⁴/(1 + x⁴), sampled on the scans' f/f1 grid with 10 % multiplicative noise
    from granfault.vibration.cli import _R
    from granfault.vibration.scan import detect_transitions

    f1, f2 = 0.7, 8.0
    f = f1 * np.array(_R)
    r = lambda x: x**4 / (1 + x**4)  # noqa: E731
    clean = r(f / f1) * (1 - r(f / f2))
    # the exact half-level crossing of the clean curve, by bisection on its falling side
    lo, hi = 3.0, 30.0
    half = 0.5 * clean.max()
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if r(mid / f1) * (1 - r(mid / f2)) > half else (lo, mid)
    rng = np.random.default_rng(3)
    for _ in range(5):
        v = clean * (1 + 0.1 * rng.standard_normal(len(f)))
        d = detect_transitions(f, v)
        # within the grid's step there (f/f1 = 10 → 14) of the true crossing
        assert abs(d["f2"] - lo) < 0.4 * lo, (d["f2"], lo)
    d = detect_transitions(f, clean)
    assert d["f2"] == pytest.approx(lo, rel=0.15)


def test_transition_detection_on_a_known_curve():
    from granfault.vibration.scan import detect_transitions

    f = [0.5, 1.0, 2.0, 4.0, 8.0, 16.0]
    v = [0.0, 0.06, 0.5, 1.0, 0.5, 0.0]
    d = detect_transitions(f, v, onset=0.03, level=0.5)
    assert d["f1"] == pytest.approx(0.75) and d["f2"] == pytest.approx(8.0) and d["f_peak"] == 4.0
    assert d["f_half_rise"] == pytest.approx(2.0)
    assert math.isnan(detect_transitions([1, 2, 3], [0.0, 0.5, 1.0])["f2"])  # no recovery in range


def test_lid_holds_the_packing_fraction_in_the_experiments_range(cross_bed):
    # the lid is placed so that the grains fill φ = 0.50 of the volume between the plate's rough
    # surface and the lid (the experiment's 0.49–0.52); at rest the bed (φ ≈ 0.55 to its top)
    # does not touch it
    prep = cross_bed.preparation
    lid = cross_bed.lid_index
    assert lid == 2 and cross_bed.n_bodies == 3
    lid_bottom = prep["lid_z"] - 0.5
    volume = cross_bed.params.area * (lid_bottom - prep["plate_top"])
    phi = cross_bed.n_particles * math.pi / 6.0 / volume
    assert 0.49 <= phi <= 0.52 and phi == pytest.approx(0.50, abs=1e-12)
    assert prep["bed_top"] < lid_bottom and prep["packing_fraction"] > phi
    # shaken hard (A = 0.3, f = 1.5: Γ = 27) the bed flies up and hits the lid, which holds it: no
    # grain centre passes the lid's sphere centres (grains nestle in its pockets at most 0.29 d
    # above its lowest surface; at A = 0.05 and Γ ≤ 256 the bed stays 0.05–0.15 d below it)
    b = cross_bed.clone()
    b.start(amplitude=0.3, frequency=1.5)
    b.record([f"body{lid}.fz"], every=10)
    top = 0.0
    for _ in range(20):
        b.run(until=b.time + 0.5)
        top = max(top, float(b.positions()[:, 2].max()))
    assert b.recorded()[f"body{lid}.fz"].max() > 0  # grains push the lid up
    assert lid_bottom < top + 0.5 and top < prep["lid_z"] - 0.2
    assert b.body(lid).pos[2] == pytest.approx(prep["lid_z"], abs=1e-12)  # a fixed lid


def test_probe_and_lid_collide_as_grains_and_the_plate_with_e_b():
    # three contact classes: e_g between grains, e_b with the plate, e_g (or restitution_probe)
    # with the probe and the lid
    bed = ShakenBed(restitution=0.9, restitution_bottom=0.5, preload_time=0.0)
    assert bed.config["grain_grain"]["restitution"] == 0.9 and bed.config["grain_body"]["restitution"] == 0.5
    assert bed.body(0).contact is None  # the plate: the grain_body class
    assert bed.body(1).contact["restitution"] == 0.9 and bed.body(2).contact["restitution"] == 0.9
    other = ShakenBed(restitution=0.9, restitution_bottom=0.5, restitution_probe=0.7,
                      preload_time=0.0)
    assert other.body(1).contact["restitution"] == 0.7


def test_time_step_follows_a_fast_vibration(cross_bed):
    from granfault.vibration.bed import STEPS_PER_PERIOD

    b = cross_bed.clone()
    b.start(amplitude=0.05, frequency=1.0)
    assert b.dt == cross_bed.dt  # 200 steps per period: unchanged
    b.start(amplitude=0.05, frequency=40.0)
    assert b.dt == pytest.approx(1.0 / (40.0 * STEPS_PER_PERIOD))


def test_cli_bed_scan_and_figures(tmp_path):
    from granfault.cli import main
    from granfault.tables import read_parquet

    out = tmp_path / "scan"
    assert main(["bed", "scan", "--preset", "quick", "--out", str(out), "--window", "10", "--transient", "2",
                 "--quiet"]) == 0
    df, meta = read_parquet(out / "scan.parquet")
    assert meta["kind"] == "vibration_scan" and meta["base"]["kn"] == 2000.0 and "wall_seconds" in meta
    assert df.height == 3 and {"f", "A", "e_g", "e_b", "v", "v_err", "v_over_vmax", "f_over_f1"} <= set(df.columns)
    assert main(["bed", "figure", str(out), "--out", str(tmp_path / "fig")]) == 0
    assert (tmp_path / "fig" / "fig6_v_over_vmax.png").stat().st_size > 1000
    assert (tmp_path / "fig" / "fig6_inset_f2_over_f1.png").is_file()
    # bad input: a clear error and exit code 2, no traceback
    assert main(["bed", "scan", "--preset", "nope", "--out", str(tmp_path / "x")]) == 2
    assert main(["bed", "scan", "--amplitudes", "-0.1", "--out", str(tmp_path / "y"), "--quiet"]) == 2


def test_stiffness_and_damping_figures_draw_their_tables(tmp_path):
    # the two figures of the issue-27 study on small synthetic tables (what they read, not the data)
    import polars as pl

    from granfault.figures import save_figure
    from granfault.vibration.plots import plot_f2_stiffness, plot_mu_damping

    tr = pl.DataFrame({"kn": [2e3, 2e4, 2e3, 2e4], "e_g": [0.5, 0.5, 0.9, 0.9], "e_b": [0.5, 0.5, 0.9, 0.9],
                       "f2_measured": [5.0, 9.0, 9.0, 20.0], "f2_seed_sem": [0.5, float("nan"), 1.0, 2.0]})
    fig = plot_f2_stiffness(tr)
    assert len(fig.axes[0].lines) >= 4
    assert save_figure(fig, tmp_path / "f2.png").stat().st_size > 1000
    mu = pl.DataFrame({"eta": [0.0] * 4 + [1.0] * 4, "seed": [3, 3, 4, 4] * 2, "f": [0.0, 1.0] * 4,
                       "mu": [0.3, 0.1, 0.32, 0.12, 0.35, 0.2, 0.36, 0.22], "mu_err": [0.01] * 8,
                       "f1_theory": [0.24] * 4 + [0.3] * 4, "f2_theory": [0.6] * 8, "status": ["ok"] * 8})
    fig = plot_mu_damping(mu)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("η = 1 (2 seeds)" in s for s in labels)
