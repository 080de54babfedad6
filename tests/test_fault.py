"""The granular fault scene: construction invariants, controls, tables, the CLI."""

import json
import math

import numpy as np
import polars as pl
import pytest
from conftest import TINY_FAULT

import granfault as gf
from granfault.cli import main, rundir
from granfault.fault.scene import BOTTOM, TOP
from granfault.tables import read_parquet, write_parquet


def test_plates_are_rough_closed_and_counted(tiny_fault):
    f = tiny_fault
    p = f.params
    sph = f.sphere_bodies()
    pos = f.positions(grains_only=False)
    n_rough = int(p.lx * p.ly)
    backing = math.ceil(p.lx) * math.ceil(p.ly)
    glued = f.preparation["glued_bottom"], f.preparation["glued_top"]
    for b in (BOTTOM, TOP):
        assert (sph == b).sum() == n_rough + backing + glued[b]
    assert f.n_particles == f.preparation["n_grains_filled"] - sum(glued)
    # rough layer: δz spread over [0, d/2] toward the gouge, backing d/2 behind the base
    z_bottom = pos[sph == BOTTOM][:n_rough, 2]
    assert 0.0 <= z_bottom.min() < 0.05 and 0.45 < z_bottom.max() <= 0.5


def test_no_overlaps_and_pressure_balance_after_preparation(tiny_fault):
    f = tiny_fault
    assert f.stats().max_overlap < 0.02
    fz = f.body(TOP).contact_force[2]
    load = f.params.pressure * f.params.area
    # at rest under P0 the grains carry the plate: within 5 % (residual motion after relax)
    assert fz == pytest.approx(load, rel=0.05)
    z = f.positions()[:, 2]
    assert (z > f.body(BOTTOM).pos[2]).all() and (z < f.body(TOP).pos[2] + 1).all()


def test_preparation_is_reproducible_from_the_seed(tiny_fault):
    again = gf.Fault(**TINY_FAULT)
    assert np.array_equal(again.positions(), tiny_fault.positions())
    other = gf.Fault(**{**TINY_FAULT, "seed": 4})
    assert not np.array_equal(other.positions()[:10], tiny_fault.positions()[:10])


def test_spring_drive_and_controls(tiny_fault):
    f = tiny_fault.clone()
    f.run(until=20.0)
    ts = f.timeseries()
    assert ts.height == 20.0 / (f.params.record_every * f.dt)
    # the spring force follows k (V t − x) and σ = F / (Lx Ly)
    s = f.law(TOP, "x").spring
    expect = s.k * (s.anchor + s.velocity * ts["t"] - ts["plate_x"])
    assert np.allclose(ts["spring_force"], expect, rtol=0, atol=1e-12)
    assert np.allclose(ts["shear_stress"], ts["spring_force"] / f.params.area)
    assert np.allclose(ts["pressure"], f.params.pressure)
    f.set_pressure(2.0)
    f.set_drive_velocity(0.0)
    f.steps(20)
    row = f.timeseries().tail(1)
    assert row["pressure"][0] == pytest.approx(2.0)
    sigma = f.shear_stress()
    f.steps(20)
    assert f.shear_stress() == pytest.approx(sigma, abs=1e-3)  # anchor frozen: only x moves


def test_recorder_groups_off_cost_nothing_and_are_absent():
    f = gf.Fault(**{**TINY_FAULT, "record": ("plate",)})
    f.steps(40)
    ts = f.timeseries()
    assert "plate_x" in ts.columns and "ke_grains" not in ts.columns and "coordination" not in ts.columns


@pytest.mark.parametrize("kwargs, name", [
    (dict(width=0.0), "width"), (dict(width=-1.0), "width"), (dict(lx=1.5), "lx"),
    (dict(pressure=0.0), "pressure"), (dict(v_drive=-0.01), "v_drive"), (dict(seed=-1), "seed"),
    (dict(record=("plate", "nonsense")), "record"),
])
def test_bad_fault_parameters(kwargs, name):
    with pytest.raises(gf.InvalidParameterError, match=name):
        gf.Fault(**{**TINY_FAULT, **kwargs})


def test_unknown_keyword_is_named():
    with pytest.raises(gf.InvalidParameterError, match="widht"):
        gf.Fault(widht=3)


def test_parquet_round_trip_with_metadata(tmp_path, tiny_fault):
    f = tiny_fault.clone()
    f.steps(100)
    path = write_parquet(f.timeseries(), tmp_path / "ts.parquet", kind="timeseries", metadata=f.metadata())
    df, meta = read_parquet(path)
    assert df.equals(f.timeseries())
    assert meta["kind"] == "timeseries" and meta["params"]["width"] == TINY_FAULT["width"]
    assert meta["seed"] == TINY_FAULT["seed"] and meta["granfault_version"] == gf.__version__
    assert pl.read_parquet(path).height == df.height  # plain polars reads it too


def test_clone_of_fault_continues_bitwise(tiny_fault):
    a = tiny_fault.clone()
    a.run(until=5.0)
    b = a.clone()
    a.run(until=15.0)
    b.run(until=15.0)
    assert np.array_equal(a.positions(), b.positions())
    assert a.timeseries().equals(b.timeseries())


# ---- command line -------------------------------------------------------------------------

def _cli(*args) -> int:
    return main(list(args))


def test_cli_resume_gives_the_same_tables_as_a_straight_run(tmp_path, tiny_preset):
    straight, split = tmp_path / "straight", tmp_path / "split"
    assert _cli("run", "fault", "--preset", "tiny", "--until", "30", "--out", str(straight), "--quiet") == 0
    assert _cli("run", "fault", "--preset", "tiny", "--until", "12", "--out", str(split), "--quiet") == 0
    assert _cli("resume", str(split), "--until", "30", "--quiet", "--threads", "1") == 0
    a, b = rundir.open_checkpoint(straight), rundir.open_checkpoint(split)
    assert a.series.height == 30.0 / (20 * 5e-3) and a.series.equals(b.series)
    assert a.time == b.time == pytest.approx(30.0) and a.state == b.state
    assert len(b.series.unique("t")) == b.series.height
    info = json.loads((split / "run.json").read_text())
    assert info["status"] == "done"
    assert (straight / "figures" / "staircase.png").stat().st_size > 1000


def test_cli_refuses_bad_preset_and_occupied_directory(tmp_path, capsys):
    assert _cli("run", "fault", "--preset", "nope", "--out", str(tmp_path / "x")) == 2
    assert "unknown preset" in capsys.readouterr().err
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "notes.txt").write_text("keep me")
    assert _cli("run", "fault", "--out", str(busy)) == 2
    assert "already holds other data" in capsys.readouterr().err
    assert [p.name for p in busy.iterdir()] == ["notes.txt"] and (busy / "notes.txt").read_text() == "keep me"
    assert _cli("resume", str(tmp_path / "nowhere")) == 2


def test_error_indicators_are_recorded_and_small(tiny_fault):
    f = tiny_fault.clone()
    f.run(until=20.0)
    err = f.error_indicators()
    # the energy balance closes to a few percent at dt = 5e-3 (first order in dt, see the Rust tests)
    assert abs(err.energy_residual_relative) < 0.05
    assert err.work_in != 0.0 and err.dissipated > 0.0 and 0 < err.max_overlap < 0.05
    assert err.wall_seconds > 0
    ts = f.timeseries()
    assert {"energy_residual", "work_in", "dissipated"} <= set(ts.columns)
    assert f.metadata()["error_indicators"]["energy_residual"] == err.energy_residual


def test_a_hertzian_fault_and_bed_build_and_record_their_law():
    # FaultParams(law="hertz"): the fault's contacts are Hertz–Mindlin at the confined speed of
    # k_n and P0 (granfault.contact.hertz_confined_speed), recorded in the parameters; the bed
    # takes the law too, at the fall speed sqrt(2 g d)
    from dataclasses import asdict

    from granfault.contact import hertz_confined_speed
    from granfault.vibration.bed import ShakenBed

    kw = dict(lx=5.0, ly=5.0, width=3.0, compress_time=5.0, thermalize_time=0.0, relax_time=2.0, seed=1)
    f = gf.Fault(**kw, law="hertz")
    cfg = f.config["grain_grain"]
    assert cfg["law"] == "hertz" and cfg["v_ref"] == pytest.approx(hertz_confined_speed(2000.0, 1.0))
    assert asdict(f.params)["law"] == "hertz"
    f.run(until=f.time + 2.0)
    assert f.gap() > 1.0
    with pytest.raises(gf.InvalidParameterError, match="law"):
        gf.FaultParams(law="linear").validate()
    b = ShakenBed(law="hertz", settle_time=10.0, preload_time=0.0, packing_fraction=None)
    assert b.config["grain_grain"]["law"] == "hertz"
    assert b.config["grain_grain"]["v_ref"] == pytest.approx(math.sqrt(2.0))
