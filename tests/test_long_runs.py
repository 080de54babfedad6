"""Issue 26: long runs of `granfault run fault`. The slip catalogue streams to the run directory at
every checkpoint (a kill loses at most one checkpoint interval of it), it is detect_slips of the
whole series however the series was cut into parts, and between checkpoints the fault holds only
the rows the next checkpoint needs."""

import json
import shutil
import signal
from itertools import pairwise

import numpy as np
import polars as pl
import pytest
from conftest import checkpoint_time, cli, preset_as, spawn, wait_for
from test_replicas import SLIPPY
from test_slips import DT, EVENTS, staircase

import granfault as gf
from granfault.cli import rundir
from granfault.fault import cli as fault_cli
from granfault.fault import detect_slips, settled_slips, slip_criterion
from granfault.tables import read_parquet

#: The slippy tiny fault as the ``tiny`` preset, run with ``--seed 7``: large slips at t ≈ 16–26,
#: 68–89, 162–199, ... (v_drive = 0.05).
SLIPPY_PRESET = {k: v for k, v in SLIPPY.items() if k != "seed"}
SEED = SLIPPY["seed"]
#: Rows per time unit of the tiny fault's series (record_every 20 × dt 5e-3).
ROWS_PER_T = 10


@pytest.fixture
def slippy_preset(monkeypatch):
    monkeypatch.setitem(fault_cli.PRESETS, "tiny", {"params": SLIPPY_PRESET, "until": 30.0})


def _run(out, until, *options) -> None:
    assert cli("run", "fault", "--preset", "tiny", "--seed", SEED, "--until", until, "--out", out, "--quiet",
               "--threads", 1, *options) == 0


def _catalogue(out) -> pl.DataFrame:
    return read_parquet(out / "slips.parquet")[0]


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """The slippy fault run straight to t = 180 (three large slips, the last open at the end)."""
    out = tmp_path_factory.mktemp("straight") / "run"
    with preset_as("tiny", SLIPPY_PRESET):
        _run(out, 180)
    return out


def _streamed(ts: pl.DataFrame, bounds, crit) -> tuple[pl.DataFrame, int]:
    """The catalogue of ``ts`` fed to settled_slips as the parts ts[a:b] of consecutive ``bounds``
    (the last call final), the way `granfault run fault` checkpoints; and the longest carry-over."""
    found, carry, longest = [], ts.head(0), 0
    for a, b in pairwise(bounds):
        carry = pl.concat([carry, ts.slice(a, b - a)])
        slips, cut = settled_slips(carry, crit, first_event=sum(s.height for s in found), final=b == ts.height)
        found.append(slips)
        carry = carry.slice(cut)
        longest = max(longest, carry.height)
    return pl.concat(found), longest


# a noisy stick (spurious crossings of v_on), two pulses 0.5 apart that merge into one slip, a record
# that starts and one that ends inside a slip
SERIES = {
    "merging": staircase(EVENTS + [(100.0, 10.0, 3.0), (110.5, 10.0, 3.0)], 700.0, noise=0.3, seed=2),
    "open ends": staircase(EVENTS + [(600.0, 20.0, 5.0)], 610.0, t_begin=305.0, noise=0.3, seed=4),
}


@pytest.mark.parametrize("name", SERIES)
@pytest.mark.parametrize("criterion", [{}, {"merge_gap": 0.0}, {"merge_gap": 20.0}, {"min_size": 0.005}],
                         ids=["defaults", "merge_gap=0", "merge_gap=20", "min_size"])
def test_catalogue_streamed_in_parts_is_detect_slips_of_the_whole_series(name, criterion):
    ts = SERIES[name]
    crit = slip_criterion(**criterion)
    whole = detect_slips(ts, **crit.as_dict())
    assert whole.height >= 3
    # cuts at random rows, every 37 rows, and around every slip's first and last sample
    rng = np.random.default_rng(0)
    edges = ((whole["t_start"].to_numpy() - ts["t"][0]) / DT).round().astype(int)
    edges = np.concatenate([edges, edges + (whole["duration"].to_numpy() / DT).round().astype(int)])
    splits = [np.unique(np.concatenate([[0, ts.height], rng.integers(1, ts.height, rng.integers(1, 60))]))
              for _ in range(10)]
    around = np.concatenate([[0, ts.height], edges - 1, edges, edges + 1, edges + 2])
    splits += [np.unique(np.r_[np.arange(0, ts.height, 37), ts.height]), np.unique(np.clip(around, 0, ts.height))]
    longest_slip = int(whole["duration"].max() / DT)
    for bounds in splits:
        streamed, carried = _streamed(ts, list(bounds), crit)
        assert streamed.equals(whole), bounds
        # the carry-over: the open slip and the quiet stretch a later slip could still merge into
        assert carried <= longest_slip + crit.merge_gap / DT + 3


def test_slip_open_at_a_part_boundary_is_reported_once(tmp_path, slippy_preset, straight):
    whole = _catalogue(straight)
    assert whole.equals(detect_slips(rundir.read_timeseries(straight), drive_velocity=SLIPPY["v_drive"]))
    slip = whole.row(1, named=True)
    assert slip["complete"] and slip["duration"] > 5
    boundary = round((slip["t_start"] + slip["t_end"]) / 2, 1)
    split = tmp_path / "split"
    _run(split, boundary)
    # at the boundary the slip is open: not settled, carried over from before its start, and in the
    # partial catalogue as incomplete
    assert rundir.read_slips(split).equals(whole.head(slip["event"]))
    carry_t = rundir.read_timeseries(split)["t"][rundir.RunDir(split).carry_from]
    assert whole["t_end"][slip["event"] - 1] < carry_t <= slip["t_start"]
    partial = _catalogue(split).row(-1, named=True)
    assert partial["t_start"] == slip["t_start"] and partial["t_end"] == pytest.approx(boundary)
    assert not partial["complete"]
    assert cli("resume", split, "--until", 180, "--quiet", "--threads", 1) == 0
    parts = json.loads((split / "manifest.json").read_text())["parts"]
    assert any(slip["t_start"] < p["t_last"] < slip["t_end"] for p in parts)  # a part ends inside the slip
    got = _catalogue(split)
    assert got.equals(whole) and got.filter(pl.col("t_start") == slip["t_start"]).height == 1


def test_a_checkpoint_leaves_in_memory_only_what_the_next_one_needs(tmp_path):
    f = gf.Fault(**SLIPPY)
    out = rundir.create(tmp_path / "run")
    info = {"scene": "fault", "preset": "test", "params": {}, "until": 120.0, "preparation": f.preparation,
            "status": "running"}
    rd = rundir.RunDir(out)
    for until in (40.0, 80.0, 120.0):  # after the first slip, inside the second (68–89), after it
        f.run(until=until)
        fault_cli._checkpoint(f, rd, info, rundir.SignalGuard())
        held, stored = f.timeseries(), rundir.read_timeseries(out)
        assert stored.height == until * ROWS_PER_T and held.equals(stored.slice(rd.carry_from))
        slips = detect_slips(stored, drive_velocity=SLIPPY["v_drive"])
        last = slips.row(-1, named=True)
        if last["complete"]:  # nothing open: at most the merge gap of quiet rows
            assert held.height <= 2.0 * ROWS_PER_T + 1
        else:  # the open slip, from the quiet row before it
            assert held["t"][0] == last["t_start"]
    assert rd.events == 2 and rundir.read_slips(out).equals(slips.head(2))


def test_sigkill_mid_run_then_resume_gives_the_straight_catalogue(tmp_path, slippy_preset):
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    _run(straight, 1100)
    whole = _catalogue(straight)
    # the killed run first stops inside a slip, then is resumed with a checkpoint after every chunk
    # and killed after the first of them, which falls (one chunk, ~540 time units, later) where a
    # slip is still unsettled: the catalogue's carry-over is not empty when the kill lands
    slip = whole.row(4, named=True)
    _run(killed, round((slip["t_start"] + slip["t_end"]) / 2, 1))
    t0 = checkpoint_time(killed)
    proc = spawn(["resume", killed, "--until", 1100, "--quiet", "--threads", 1, "--checkpoint", 0], SLIPPY_PRESET)
    wait_for(lambda: checkpoint_time(killed) > t0, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    t_kill = checkpoint_time(killed)
    assert t0 < t_kill < 1100
    kept = rundir.read_slips(killed)  # what the kill left: the slips settled by the last checkpoint
    assert 0 < kept.height < whole.height and kept.equals(whole.head(kept.height))
    carry_t = rundir.read_timeseries(killed)["t"][rundir.RunDir(killed).carry_from]
    assert carry_t <= whole["t_start"][kept.height] < t_kill  # an unsettled slip in the carry-over
    assert cli("resume", killed, "--quiet", "--threads", 2) == 0
    assert _catalogue(killed).equals(whole)
    assert rundir.read_slips(killed).equals(rundir.read_slips(straight))


def test_manifest_without_a_streamed_catalogue_resumes_to_the_same_catalogue(tmp_path, slippy_preset, straight):
    """A format-2 directory written before the catalogue was streamed restarts the detection at row 0."""
    old = tmp_path / "old"
    _run(old, 80)
    manifest = json.loads((old / "manifest.json").read_text())
    del manifest["slips"]
    (old / "manifest.json").write_text(json.dumps(manifest))
    shutil.rmtree(old / "slips")
    assert rundir.read_slips(old).height == 0
    assert cli("resume", old, "--until", 180, "--quiet", "--threads", 1) == 0
    assert _catalogue(old).equals(_catalogue(straight))


def test_damaged_slip_part_is_refused(tmp_path, slippy_preset, capsys):
    out = tmp_path / "run"
    _run(out, 80)
    part = out / json.loads((out / "manifest.json").read_text())["slips"]["parts"][0]["file"]
    part.write_bytes(part.read_bytes()[:-50])
    with pytest.raises(gf.RunDirectoryError, match="does not match its checksum"):
        rundir.read_slips(out)
    capsys.readouterr()
    assert cli("resume", out, "--until", 180, "--quiet") == 2
    err = capsys.readouterr().err
    assert part.name in err and "does not match its checksum" in err


def test_set_overrides_a_preset_field_and_is_recorded(tmp_path, tiny_preset, capsys):
    """`--set k_drive=3 --set dt=none` runs the preset with those fields changed: the same fault as
    FaultParams with them, recorded in run.json (and so resumed with them)."""
    out = tmp_path / "run"
    assert cli("run", "fault", "--preset", "tiny", "--until", 5, "--set", "k_drive=3", "--set", "dt=none",
               "--out", out, "--quiet", "--threads", 1) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["overrides"] == {"k_drive": 3.0, "dt": None}
    assert info["params"]["k_drive"] == 3.0 and info["params"]["dt"] is None
    f = gf.Fault(**{**fault_cli.PRESETS["tiny"]["params"], "k_drive": 3.0, "dt": None, "seed": 0})
    f.run(until=5.0)
    assert rundir.open_checkpoint(out).state == f._sim.to_bytes()


@pytest.mark.parametrize(("item", "needle"), [
    ("kdrive=3", "NAME one of"), ("k_drive", "NAME=VALUE"), ("k_drive=soft", "is not a number"),
    ("seed=2", "the seed has --seed"), ("record_every=2.5", "is not an integer"),
    ("k_drive=-1", "`k_drive`"),
])
def test_set_refuses_bad_items_naming_them(tmp_path, tiny_preset, capsys, item, needle):
    assert cli("run", "fault", "--preset", "tiny", "--set", item, "--out", tmp_path / "r", "--quiet") == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert not (tmp_path / "r").exists()
