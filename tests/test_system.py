"""The general System: construction, running, exact copies, bad input, the guard."""

import _thread
import pickle
import threading
import time

import numpy as np
import pytest
from conftest import lattice

import granfault as gf


def same(a: gf.System, b: gf.System) -> bool:
    return (a.step == b.step and np.array_equal(a.positions(), b.positions())
            and np.array_equal(a.velocities(), b.velocities()) and np.array_equal(a.omegas(), b.omegas()))


def test_run_until_is_absolute_time_in_whole_steps(gas):
    n = gas.run(until=0.1)
    assert n == 100 and gas.step == 100
    assert gas.run(until=0.1) == 0  # already there
    gas.steps(5)
    assert gas.step == 105 and gas.time == pytest.approx(0.105)


def test_head_on_collision_restitution():
    sim = gf.System(np.array([[5, 5, 5.0], [5, 5, 6.2]]), lx=10, ly=10,
                    velocities=np.array([[0, 0, 1.0], [0, 0, -1.0]]), dt=1e-4)
    sim.run(until=1.0)
    v = sim.velocities()[:, 2]
    # at t_c/dt ≈ 500 the measured e is within 0.3 % of the requested 0.8
    assert -v[0] == pytest.approx(0.8, rel=3e-3) and v[1] == pytest.approx(0.8, rel=3e-3)
    assert sim.momentum() == pytest.approx([0, 0, 0], abs=1e-14)


def test_clone_snapshot_and_pickle_continue_bitwise(gas):
    gas.run(until=0.5)
    twin = gas.clone()
    restored = gf.System.from_bytes(gas.to_bytes())
    pickled = pickle.loads(pickle.dumps(gas))
    for s in (gas, twin, restored, pickled):
        s.run(until=1.5)
    assert gas.n_particles == 125
    for s in (twin, restored, pickled):
        assert same(gas, s)


def test_save_load_file(tmp_path, gas):
    gas.run(until=0.2)
    p = gas.save(tmp_path / "s.gfs")
    back = gf.System.load(p)
    gas.steps(300)
    back.steps(300)
    assert same(gas, back)


def test_thread_count_does_not_change_bits(gas):
    two = gas.clone()
    two.threads = 2
    gas.run(until=1.0)
    two.run(until=1.0)
    assert same(gas, two)


def test_corrupted_and_truncated_snapshots_raise(gas):
    data = bytearray(gas.to_bytes())
    with pytest.raises(gf.SnapshotError, match="truncated"):
        gf.System.from_bytes(bytes(data[:-10]))
    data[len(data) // 2] ^= 0xFF
    with pytest.raises(gf.SnapshotError, match="checksum"):
        gf.System.from_bytes(bytes(data))
    with pytest.raises(gf.SnapshotError):
        gf.System.from_bytes(b"not a snapshot at all, not at all")


def test_frictionless_system_has_no_history():
    pos = lattice(4)
    sim = gf.System(pos, lx=6, ly=6, grain_grain=gf.Contact(mu=0.0))
    sim.steps(10)
    assert not sim.has_history and sim._sim.history_bytes == 0
    assert gf.System(pos, lx=6, ly=6).has_history


@pytest.mark.parametrize("kwargs, name, exc", [
    (dict(grain_grain=gf.Contact(restitution=0.0)), "grain_grain.restitution", gf.InvalidParameterError),
    (dict(grain_grain=gf.Contact(restitution=1.01)), "grain_grain.restitution", gf.InvalidParameterError),
    (dict(grain_grain=gf.Contact(mu=-0.1)), "grain_grain.mu", gf.InvalidParameterError),
    (dict(dt=-1e-3), "dt", gf.InvalidParameterError),
    (dict(dt=0.05), "dt", gf.InvalidParameterError),
    (dict(radius=-0.5), "radii", gf.InvalidParameterError),
    (dict(mass=0.0), "masses", gf.InvalidParameterError),
    (dict(gravity=-9.8), "gravity", gf.InvalidParameterError),
    (dict(lx=1.5), "lx", gf.InvalidParameterError),
    (dict(velocities=np.zeros((3, 3))), "velocities", gf.InvalidTypeError),
])
def test_bad_input_names_the_parameter(kwargs, name, exc):
    pos = lattice(3)
    args = dict(lx=6.0, ly=6.0)
    args.update(kwargs)
    with pytest.raises(exc, match=name.replace(".", r"\.")) as info:
        gf.System(pos, **args)
    assert isinstance(info.value, (ValueError, TypeError))


def test_bad_shapes_and_nan():
    with pytest.raises(gf.InvalidTypeError, match="positions"):
        gf.System(np.zeros((4, 2)), lx=6, ly=6)
    pos = lattice(3)
    pos[1, 0] = np.nan
    with pytest.raises(gf.InvalidParameterError, match="positions"):
        gf.System(pos, lx=6, ly=6)


def test_plate_cutting_into_grains_is_refused():
    pos = lattice(3)
    plate = gf.Body(np.array([[x, y, pos[0, 2] + 0.3] for x in range(6) for y in range(6)], float))
    with pytest.raises(gf.InvalidParameterError, match="overlap"):
        gf.System(pos, lx=6, ly=6, bodies=[plate])


def test_instability_stops_with_step_particle_and_keeps_records():
    pos = lattice(3)
    vel = np.zeros_like(pos)
    vel[4] = [0, 0, 200.0]  # grain 4 rams its upper neighbour
    sim = gf.System(pos, lx=6, ly=6, velocities=vel, dt=2e-3, max_overlap=0.1)
    sim.record(["time", "ke_trans"], every=1)
    with pytest.raises(gf.InstabilityError) as info:
        sim.run(until=1.0)
    err = info.value
    assert err.reason == "overlap" and err.particle in (4, 13) and err.step > 0
    assert sim.step == err.step - 1 == err.restored_step
    rec = sim.recorded()
    assert len(rec["time"]) == sim.step  # everything up to the last good step
    assert np.isfinite(sim.positions()).all()


def test_ctrl_c_stops_cleanly_and_the_run_can_continue():
    pos = lattice(8, spacing=1.1)
    sim = gf.System(pos, lx=8.8, ly=8.8, velocities=np.random.default_rng(0).normal(0, 1, pos.shape), dt=1e-3)
    threading.Timer(0.3, _thread.interrupt_main).start()
    t0 = time.perf_counter()
    with pytest.raises(gf.Interrupted):
        sim.run(until=1e6)
    assert time.perf_counter() - t0 < 5.0
    step = sim.step
    sim.steps(10)
    assert sim.step == step + 10 and np.isfinite(sim.positions()).all()


def test_vibrating_body_follows_its_law():
    plate = gf.Body(np.array([[x + 0.5, y + 0.5, 0.0] for x in range(6) for y in range(6)], float),
                    z=gf.Vibration(amplitude=0.1, frequency=2.0))
    sim = gf.System(np.array([[3.0, 3.0, 3.0]]), lx=6, ly=6, bodies=[plate], dt=1e-3)
    sim.run(until=0.125)  # a quarter period: z = A
    assert sim.body(0).pos[2] == pytest.approx(0.1, abs=1e-12)
    assert sim.body(0).vel[2] == pytest.approx(0.0, abs=1e-9)


def test_run_many_matches_individual_runs(gas):
    copies = [gas.clone() for _ in range(3)]
    for k, c in enumerate(copies):
        v = c.velocities()
        v[0, 0] += 0.1 * k
        c.set_velocities(v)
    alone = [c.clone() for c in copies]
    gf.run_many(copies, until=0.3, threads=2, chunk=0.1)
    for c, a in zip(copies, alone):
        a.run(until=0.3)
        assert same(c, a)
    with pytest.raises(gf.InvalidParameterError, match="twice"):
        gf.run_many([gas, gas], until=1.0)


def test_coarse_dt_warns_and_paper_dt_does_not():
    import warnings

    from granfault.system import CoarseTimeStepWarning
    pos = lattice(3)
    with pytest.warns(CoarseTimeStepWarning, match="steps"):
        gf.System(pos, lx=6, ly=6, dt=7e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gf.System(pos, lx=6, ly=6, dt=5e-3)


def test_the_boundary_is_typed():
    """body(), stats(), energy_books(), contact_scales() are frozen dataclasses; contacts() and
    recorded() are polars DataFrames; law() gives the law object back, and setting it again
    changes nothing."""
    import dataclasses

    import polars as pl

    from granfault.state import BodyState, ContactScale, ContactStats, EnergyBooks

    plate = gf.Body(np.array([[x + 0.5, y + 0.5, 0.0] for x in range(6) for y in range(6)], float),
                    z=gf.Free(force=-1.0, spring=gf.Spring(k=2.0, velocity=0.1)))
    sim = gf.System(lattice(3, spacing=1.05) + [1.5, 1.5, 1.0], lx=6, ly=6, bodies=[plate], gravity=1.0,
                    dt=1e-3, track_energy=True)
    sim.record(["time", "body0.z", "contacts_gb"], every=5)
    sim.add_pulse(0, "z", 0.5, t_start=0.0, duration=0.05, omega=20.0)
    sim.steps(100)
    body = sim.body(0)
    assert isinstance(body, BodyState) and len(body.pos) == 3 and body.n_spheres == 36
    with pytest.raises(dataclasses.FrozenInstanceError):
        body.mass = 2.0  # type: ignore[misc]
    assert isinstance(sim.stats(), ContactStats) and isinstance(sim.energy_books(), EnergyBooks)
    assert all(isinstance(c, ContactScale) for c in sim.contact_scales())
    c = sim.contacts()
    assert isinstance(c, pl.DataFrame) and c.columns == ["i", "j", "overlap", "fx", "fy", "fz"]
    assert c.schema["i"] == pl.Int64 and c.height == sim.stats().contacts_gg + sim.stats().contacts_gb
    rec = sim.recorded()
    assert isinstance(rec, pl.DataFrame) and rec.columns == ["time", "body0.z", "contacts_gb"] and rec.height == 20
    law = sim.law(0, "z")
    assert isinstance(law, gf.Free) and law.force == -1.0 and law.spring.k == 2.0 and len(law.pulses) == 1
    assert law.pulses[0] == gf.Pulse(amplitude=0.5, t_start=0.0, duration=0.05, omega=20.0)
    twin = sim.clone()
    twin.set_law(0, "z", twin.law(0, "z"))
    assert twin.law(0, "z") == law and isinstance(sim.law(0, "x"), gf.Fixed)
    sim.steps(50)
    twin.steps(50)
    assert same(sim, twin) and sim.body(0) == twin.body(0)


def test_hertzian_contacts_from_python():
    # Contact(law="hertz"): a head-on collision at v_ref has the class's restitution (to the
    # scheme's first-order error at the automatic dt, ~13 steps per contact), slower impacts
    # rebound more (the Hertzian e rises as the speed falls); a bad law is named
    def rebound(v: float, v_ref: float = 1.0) -> float:
        c = gf.Contact(law="hertz", mu=0.0, v_ref=v_ref)
        s = gf.System(np.array([[5.0, 5.0, 5.0], [5.0, 5.0, 6.001]]), lx=10, ly=10,
                      velocities=np.array([[0.0, 0.0, v / 2], [0.0, 0.0, -v / 2]]), grain_grain=c)
        s.run(until=0.05 / v + 1.0)
        vel = s.velocities()
        return float((vel[1, 2] - vel[0, 2]) / v)

    assert rebound(1.0) == pytest.approx(0.8, abs=0.01)
    assert rebound(0.1) > rebound(1.0) + 0.03
    assert rebound(0.1, v_ref=0.1) == pytest.approx(0.8, abs=0.01)
    s = gf.System(np.zeros((1, 3)) + 5.0, lx=10, ly=10, grain_grain=gf.Contact(law="hertz"), dt=1e-3)
    assert s.config["grain_grain"]["law"] == "hertz"
    with pytest.raises(gf.InvalidParameterError, match=r"grain_grain\.law"):
        gf.System(np.zeros((1, 3)) + 5.0, lx=10, ly=10, grain_grain=gf.Contact(law="hertzian"), dt=1e-3)
    with pytest.raises(gf.InvalidParameterError, match=r"grain_body\.law"):
        gf.System(np.zeros((1, 3)) + 5.0, lx=10, ly=10, grain_grain=gf.Contact(law="hertz"),
                  grain_body=gf.Contact(), dt=1e-3)
