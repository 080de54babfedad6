"""The vibrated fault (Capozza et al., review §3b): the bottom plate's vibration and μ(f)."""

import math

import numpy as np
import pytest

import granfault as gf
from granfault.fault.scene import BOTTOM
from granfault.vibration.theory import capozza_f1
from granfault.vibration.vibrated_fault import (
    SMALL_FAULT,
    detect_friction_drop,
    masses,
    measure_friction,
    prepare_vibrated,
    theory_frequencies,
    vibrate_bottom,
)


def test_bottom_plate_vibrates_from_where_it_is(tiny_fault):
    f = tiny_fault.clone()
    f.run(until=1.0)
    z0, t0 = f.body(BOTTOM).pos[2], f.time
    vibrate_bottom(f, amplitude=0.1, frequency=0.5)
    f.run(until=t0 + 0.5)  # a quarter period: Z = z0 + A
    assert f.body(BOTTOM).pos[2] == pytest.approx(z0 + 0.1 * math.sin(2 * math.pi * 0.5 * (f.time - t0)), abs=1e-12)
    assert f.body(BOTTOM).pos[2] == pytest.approx(z0 + 0.1, abs=1e-3)


def test_theory_uses_the_fault_masses_and_load(tiny_fault):
    m = masses(tiny_fault)
    p = tiny_fault.params
    assert m["normal_force"] == pytest.approx(p.pressure * p.lx * p.ly)
    assert m["mass_layer"] == pytest.approx(tiny_fault.n_particles)  # unit grains
    th = theory_frequencies(tiny_fault, 0.1)
    assert th["f1"] == pytest.approx(math.sqrt(m["normal_force"] / ((m["mass_layer"] + m["mass_top"]) * 0.1))
                                     / (2 * math.pi))
    assert th["f2"] / th["f1"] == pytest.approx(math.sqrt(2 * math.pi))
    assert theory_frequencies(tiny_fault, 0.1, damping=0.5)["f1"] > th["f1"]


@pytest.fixture(scope="module")
def loaded_fault():
    """The scans' small fault: spring pre-stretched to 0.9 of the friction guess (slides soon)."""
    return gf.Fault(**SMALL_FAULT, seed=3)


def test_friction_drops_under_vibration_above_f1(loaded_fault):
    tiny_fault = loaded_fault
    # Capozza et al.: above f1 the layer detaches every cycle and μ falls. At f = 2.5 f1 (A = 0.1,
    # plate acceleration 6 times the load per unit mass) the drop must exceed 5 error bars.
    static = tiny_fault.clone()
    shaken = tiny_fault.clone()
    f1 = theory_frequencies(tiny_fault, 0.1)["f1"]
    vibrate_bottom(shaken, amplitude=0.1, frequency=2.5 * f1)
    gf.run_many([static, shaken], until=20.0, threads=2)
    a = measure_friction(static, transient=0.0, window=60.0)
    b = measure_friction(shaken, transient=0.0, window=60.0)
    assert a["mu"] > 0.1
    assert b["mu"] < a["mu"] - 5 * math.hypot(a["mu_err"], b["mu_err"])


def test_friction_drop_detection_on_a_known_curve():
    f = [0.0, 0.1, 0.2, 0.3, 0.5, 1.0, 2.0, 4.0]
    mu = [0.30, 0.30, 0.20, 0.10, 0.10, 0.10, 0.20, 0.30]
    d = detect_friction_drop(f, mu)
    assert d["f1"] == pytest.approx(0.2) and d["f2"] == pytest.approx(2.0)
    assert d["mu_min"] == pytest.approx(0.10) and d["mu_static"] == pytest.approx(0.30)


def test_bad_vibration_is_refused(tiny_fault):
    f = tiny_fault.clone()
    with pytest.raises(gf.InvalidParameterError, match="amplitude"):
        vibrate_bottom(f, amplitude=-0.1, frequency=1.0)
    with pytest.raises(gf.InvalidParameterError, match="frequency"):
        vibrate_bottom(f, amplitude=0.1, frequency=0.0)
    with pytest.raises(gf.InvalidParameterError, match="amplitude"):
        capozza_f1(normal_force=1.0, mass_total=1.0, mass_layer=0.5, amplitude=-1.0)


def test_gap_bounds_follow_the_plates_of_a_vibrated_fault():
    params = gf.FaultParams(**SMALL_FAULT, seed=3)
    f = prepare_vibrated(params)
    assert f.config["z_relative_to"] == (0, 1)
    vibrate_bottom(f, amplitude=0.05, frequency=1.0)
    z0 = f.body(1).pos[2]
    f.run(until=5.0)
    assert np.isfinite(f.positions()).all() and f.body(1).pos[2] != z0


def test_cli_vibrated_fault_scan_and_figure(tmp_path):
    from granfault.cli import main
    from granfault.tables import read_parquet

    out = tmp_path / "vf"
    assert main(["vibrated-fault", "scan", "--preset", "quick", "--out", str(out), "--quiet"]) == 0
    df, meta = read_parquet(out / "mu_scan.parquet")
    assert df.height == 3 and df.get_column("f").to_list() == [0.0, 0.2, 0.6]
    assert meta["scene"] == "vibrated_fault" and "detected" in meta
    assert main(["vibrated-fault", "figure", str(out)]) == 0
    assert (out / "mu_f.png").stat().st_size > 1000


def test_capozza_bath_damps_the_layer_from_the_drive_on():
    # FaultParams.damping = η puts the bath −m η v on the grains of the driven fault (not on the
    # preparation, which stays the review's): the same seed prepares the same packing, and the
    # damped layer's kinetic energy after a vibrated stretch is lower; the scan's theory uses η
    from dataclasses import replace

    from granfault.vibration.vibrated_fault import scan_fault

    p = gf.FaultParams(**SMALL_FAULT, seed=3)
    plain, damped = gf.Fault.from_params(p), gf.Fault.from_params(replace(p, damping=2.0))
    assert plain.config["damping"] == 0.0 and damped.config["damping"] == 2.0
    assert np.array_equal(plain.positions(), damped.positions())
    for f in (plain, damped):
        vibrate_bottom(f, amplitude=0.1, frequency=1.0)
    gf.run_many([plain, damped], until=plain.time + 10.0, threads=2)
    assert damped.kinetic_energy() < 0.7 * plain.kinetic_energy()
    books = damped.energy_books()
    assert abs(books.residual) < 1e-2 * books.scale  # the bath's loss is booked
    df = scan_fault(replace(p, damping=2.0, compress_time=2.0, thermalize_time=0.0, relax_time=0.0),
                    [1.0], amplitude=0.1, transient=0.5, window=1.0, include_static=False)
    row = df.row(0, named=True)
    assert row["eta"] == 2.0 and row["f1_theory"] > row["f1_theory_undamped"]


def test_fast_vibration_lowers_the_time_step(tiny_fault):
    from granfault.vibration.bed import STEPS_PER_PERIOD

    f = tiny_fault.clone()
    dt0 = f.dt
    vibrate_bottom(f, amplitude=0.05, frequency=2.0)  # 100 steps per period: unchanged
    assert f.dt == dt0
    vibrate_bottom(f, amplitude=0.05, frequency=32.0)
    assert f.dt == pytest.approx(1.0 / (32.0 * STEPS_PER_PERIOD))
    f.run(until=f.time + 0.5)
