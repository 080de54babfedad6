"""Issue 23: run directories, signals, validation and round trips (each test fails on be837af)."""

import errno
import json
import math
import os
import shutil
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import TINY, checkpoint_time, cli, preset_as, spawn, wait_for

import granfault as gf
from granfault.cli import rundir
from granfault.tables import read_metadata

# the tiny preset with a long preparation (~1.5 s), so a signal can land inside it
BED = {"seed": 0}
SLOW_PREP = {**TINY, "compress_time": 200.0, "thermalize_time": 200.0, "relax_time": 200.0}


# ---- finding 1: a checkpoint is one atomic step ----------------------------------------------

def test_failure_between_checkpoint_files_leaves_a_resumable_directory(tmp_path, tiny_preset, monkeypatch):
    straight, split = tmp_path / "straight", tmp_path / "split"
    assert cli("run", "fault", "--preset", "tiny", "--out", straight, "--quiet", "--threads", 1) == 0
    # the disk fills up while the second checkpoint (t = 30) writes its state: the series (or its
    # part) is already on disk
    real_replace, calls = os.replace, []

    def replace(src, dst):
        if "state" in Path(dst).name or Path(dst).parent.name == "state":
            calls.append(dst)
            if len(calls) == 2:
                raise OSError(errno.ENOSPC, "No space left on device")
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", replace)
    try:
        rc = cli("run", "fault", "--preset", "tiny", "--out", split, "--quiet", "--threads", 1, "--checkpoint", 0)
    except OSError:
        rc = None
    monkeypatch.setattr(os, "replace", real_replace)
    assert rc == 2 and len(calls) == 2
    assert cli("resume", split, "--quiet", "--threads", 1) == 0
    a, b = rundir.open_checkpoint(straight), rundir.open_checkpoint(split)
    assert a.series.equals(b.series) and a.state == b.state
    assert (split / "slips.parquet").is_file()


def test_format_1_directory_ahead_of_its_state_is_repaired(tmp_path, tiny_preset):
    """What be837af left behind after a failure between its two writes still resumes."""
    from granfault.tables import write_parquet

    straight, old = tmp_path / "straight", tmp_path / "old"
    assert cli("run", "fault", "--preset", "tiny", "--out", straight, "--quiet", "--threads", 1) == 0
    f = gf.Fault(**TINY)  # the preset's fault (seed 0)
    info = json.loads((straight / "run.json").read_text())
    old.mkdir()
    (old / "state.gfs").write_bytes(f._sim.to_bytes())   # the state at t = 0 ...
    g = f.clone()
    g.run(until=20.0)
    write_parquet(g.timeseries(), old / "timeseries.parquet", kind="timeseries")   # ... the series at t = 20
    (old / "run.json").write_text(json.dumps({**info, "status": "running", "time": 0.0}))
    assert cli("resume", old, "--quiet", "--threads", 1) == 0
    a, b = rundir.open_checkpoint(straight), rundir.open_checkpoint(old)
    assert a.series.equals(b.series) and a.state == b.state
    assert not (old / "state.gfs").exists() and not (old / "timeseries.parquet").exists()


def test_damaged_part_or_state_is_refused_naming_what_is_missing(tmp_path, tiny_preset, capsys):
    out = tmp_path / "run"
    assert cli("run", "fault", "--preset", "tiny", "--until", 12, "--out", out, "--quiet", "--threads", 1) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    part = out / manifest["parts"][0]["file"]
    part.write_bytes(part.read_bytes()[:-100])          # a half-written Parquet part
    assert cli("resume", out, "--until", 20, "--quiet") == 2
    err = capsys.readouterr().err
    assert "does not match its checksum" in err and "Intact" in err and "Traceback" not in err
    part.unlink()
    assert cli("resume", out, "--until", 20, "--quiet") == 2
    assert "is missing" in capsys.readouterr().err
    (out / manifest["state"]["file"]).unlink()
    (out / "manifest.json").unlink()
    assert cli("resume", out, "--until", 20, "--quiet") == 2
    assert "holds no checkpoint" in capsys.readouterr().err


# ---- finding 3: a deleted time series is refused ------------------------------------------------

def test_resume_without_the_time_series_is_refused(tmp_path, tiny_preset, capsys):
    out = tmp_path / "run"
    assert cli("run", "fault", "--preset", "tiny", "--until", 12, "--out", out, "--quiet", "--threads", 1) == 0
    (out / "timeseries.parquet").unlink(missing_ok=True)   # format 1
    shutil.rmtree(out / "timeseries", ignore_errors=True)  # format 2
    capsys.readouterr()
    assert cli("resume", out, "--until", 20, "--quiet") == 2
    err = capsys.readouterr().err
    assert "is missing" in err and "slips" not in err


# ---- finding 7 and the bit-for-bit resume: signals ----------------------------------------------

def test_sigkill_mid_run_then_resume_is_bitwise_the_straight_run(tmp_path, tiny_preset):
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    assert cli("run", "fault", "--preset", "tiny", "--until", 700, "--out", straight, "--quiet",
                "--threads", 1) == 0
    proc = spawn(["run", "fault", "--preset", "tiny", "--until", 700, "--out", killed, "--quiet",
                   "--threads", 1, "--checkpoint", 0], TINY)
    wait_for(lambda: checkpoint_time(killed) > 0, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    t_kill = checkpoint_time(killed)
    assert 0 < t_kill < 700
    assert cli("resume", killed, "--quiet", "--threads", 2) == 0
    a, b = rundir.open_checkpoint(straight), rundir.open_checkpoint(killed)
    assert a.series.equals(b.series) and a.state == b.state and a.time == b.time
    assert len(a.series) == 7000
    from granfault.tables import read_parquet
    sa, sb = read_parquet(straight / "slips.parquet")[0], read_parquet(killed / "slips.parquet")[0]
    ga, gb = read_parquet(straight / "gutenberg.parquet")[0], read_parquet(killed / "gutenberg.parquet")[0]
    assert sa.equals(sb) and ga.equals(gb)


def test_sigterm_writes_a_final_checkpoint_and_a_partial_catalogue(tmp_path):
    out = tmp_path / "run"
    proc = spawn(["run", "fault", "--preset", "tiny", "--until", 100000, "--out", out, "--quiet",
                   "--threads", 1, "--checkpoint", 1000], TINY)
    wait_for(lambda: (out / "manifest.json").is_file() or (out / "state.gfs").is_file(), proc)
    time.sleep(1.5)  # well into the first chunk, far from the next checkpoint
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 143
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "terminated" and checkpoint_time(out) > 0
    meta = read_metadata(out / "slips.parquet")
    assert meta["partial"] is True and meta["time"] == pytest.approx(checkpoint_time(out))
    assert read_metadata(out / "gutenberg.parquet")["partial"] is True


def test_unstable_run_writes_a_partial_catalogue(tmp_path, tiny_preset, monkeypatch):
    from granfault.fault.scene import Fault

    real_run = Fault.run

    def run(self, *, until):  # the engine's instability, injected after some recorded time
        real_run(self, until=min(until, 20.0))
        raise gf.InstabilityError("non-finite velocity", step=self.step, particle=0, reason="nan")

    monkeypatch.setattr(Fault, "run", run)
    out = tmp_path / "run"
    assert cli("run", "fault", "--preset", "tiny", "--out", out, "--quiet", "--threads", 1) == 3
    meta = read_metadata(out / "slips.parquet")
    assert meta["partial"] is True and meta["status"].startswith("unstable") and meta["time"] == pytest.approx(20)


def test_ctrl_c_during_preparation_leaves_a_resumable_directory(tmp_path):
    out = tmp_path / "run"
    proc = spawn(["run", "fault", "--preset", "tiny", "--until", 5, "--out", out, "--threads", 1], SLOW_PREP)
    wait_for(lambda: "preparing" in (proc.stdout.readline() or ""), proc)
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=60) == 130
    assert json.loads((out / "run.json").read_text())["status"] == "preparing"
    proc = spawn(["resume", out, "--quiet", "--threads", 1], SLOW_PREP)
    assert proc.wait(timeout=120) == 0, proc.stderr.read()
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "done" and rundir.open_checkpoint(out).time == pytest.approx(5.0)


# ---- finding 2: every object round-trips whole ----------------------------------------------------

def test_fault_pickle_bytes_and_file_round_trips_keep_recording(tmp_path, tiny_fault):
    import pickle

    f = tiny_fault.clone()
    f.run(until=10.0)
    copies = {"pickle": pickle.loads(pickle.dumps(f)), "file": gf.Fault.load(f.save(tmp_path / "f.gfs")),
              "bytes": gf.Fault.from_bytes(f.to_bytes())}
    f.run(until=30.0)
    for how, g in copies.items():
        assert g.params == f.params and g.preparation == f.preparation, how
        g.run(until=30.0)
        assert np.array_equal(g.positions(), f.positions()), how
    ts = f.timeseries()
    assert ts.height == 300 and copies["pickle"].timeseries().equals(ts) and copies["file"].timeseries().equals(ts)
    # to_bytes keeps the recorder but not the samples before it (documented): the rows after t = 10
    assert copies["bytes"].timeseries().equals(ts.filter(ts["t"] > 10.0 + 1e-9))
    assert copies["bytes"].slips().columns == f.slips().columns
    with pytest.raises(gf.SnapshotError, match="bare engine state"):
        gf.Fault.from_bytes(gf.System.to_bytes(f))


def test_system_and_bed_pickle_keep_the_recorder(tmp_path):
    import pickle

    s = gf.System(np.array([[5, 5, 5.0], [5, 5, 6.2]]), lx=10, ly=10, velocities=np.array([[0, 0, 1.0], [0, 0, -1.0]]))
    s.record(["time", "ke_trans"], every=3)
    s.steps(10)
    s2 = pickle.loads(pickle.dumps(s))
    s.steps(10)
    s2.steps(10)
    assert s.recorded().height == 6 and s.recorded().equals(s2.recorded())
    bed = gf.ShakenBed(**BED)
    bed.record(["time", "ke_trans"], every=5)
    bed.steps(20)
    for b2 in (pickle.loads(pickle.dumps(bed)), gf.ShakenBed.load(bed.save(tmp_path / "bed.gfs"))):
        assert b2.params == bed.params and b2.preparation == bed.preparation
        b2.steps(20)
        assert b2.recorded().height == 8


# ---- finding 4: no hang in the preparation --------------------------------------------------------

@pytest.mark.timeout(60)
def test_kick_interval_below_a_step_is_refused_not_a_hang():
    with pytest.raises(gf.InvalidParameterError, match="kick_interval"):
        gf.Fault(lx=4, ly=4, width=3, kick_interval=1e-9, compress_time=1, thermalize_time=1, relax_time=1)
    # a thermalisation remainder shorter than a step ends the kicks instead of looping on 0 steps
    f = gf.Fault(lx=4, ly=4, width=3, kick_interval=0.5, compress_time=1, thermalize_time=1.0000000001,
                 relax_time=1, dt=5e-3)
    assert f.preparation["kicks"] in (2, 3)


# ---- findings 5 and 6: one validation layer, named errors ----------------------------------------

@pytest.fixture(scope="module")
def done_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("done") / "run"
    with preset_as("tiny", TINY):
        assert cli("run", "fault", "--preset", "tiny", "--until", 12, "--out", out, "--quiet", "--threads", 1) == 0
    return out


def _refused(capsys, argv, *needles) -> str:
    """`granfault ARGV` is refused (exit code 2, from the parser or a named error), no traceback."""
    try:
        rc = cli(*argv)
    except SystemExit as exc:  # argparse
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2, (argv, err)
    assert "Traceback" not in err and all(n in err for n in needles), (argv, err)
    return err


@pytest.mark.parametrize("until", ["10", "-10", "nan", "inf"])
def test_resume_until_must_be_finite_and_later(done_run, capsys, until):
    before = (done_run / "run.json").read_text()
    _refused(capsys, ["resume", done_run, f"--until={until}", "--quiet"], "--until")
    assert (done_run / "run.json").read_text() == before and "NaN" not in before


def test_resume_of_a_done_run_needs_a_later_until(done_run, capsys):
    _refused(capsys, ["resume", done_run, "--quiet"], "is done at t = 12")


@pytest.mark.parametrize("argv, needle", [
    (["run", "fault", "--until", "inf"], "--until"),
    (["run", "fault", "--checkpoint", "nan"], "--checkpoint"),
    (["run", "fault", "--checkpoint", "-1"], "--checkpoint"),
    (["run", "fault", "--threads", "0"], "--threads"),
    (["run", "fault", "--threads", "-1"], "--threads"),
    (["vibrated-fault", "scan", "--frequencies=-1"], "--frequencies"),
    (["vibrated-fault", "scan", "--frequencies=nan"], "--frequencies"),
    (["stability", "--until=-1"], "--until"),
    (["figure", "response", "missing.parquet"], "does not exist"),
])
def test_cli_refuses_bad_numbers_before_any_work(tmp_path, capsys, argv, needle):
    out = tmp_path / "out"
    if argv[0] != "figure":
        argv = [*argv, "--out", str(out)]
    _refused(capsys, argv, needle)
    assert not out.exists() or not any(out.iterdir())


def test_resume_threads_are_checked_like_run(done_run, capsys):
    for n in ("0", "-1"):
        _refused(capsys, ["resume", done_run, "--until", "20", "--threads", n], "--threads")


def test_out_under_a_file_or_read_only_is_refused_before_preparing(tmp_path, capsys, monkeypatch):
    (tmp_path / "file").write_text("x")
    _refused(capsys, ["run", "fault", "--out", tmp_path / "file" / "run"], "--out", "is a file")
    from granfault.fault import scene

    def no_prep(*a, **k):
        raise AssertionError("prepared before checking --out")

    monkeypatch.setattr(scene.Fault, "_prepare", no_prep)
    real_open = open

    def read_only(path, mode="r", *a, **k):
        if "w" in mode and "ro" in str(path):
            raise OSError(errno.EROFS, "Read-only file system")
        return real_open(path, mode, *a, **k)

    monkeypatch.setattr("builtins.open", read_only)
    _refused(capsys, ["run", "fault", "--out", tmp_path / "ro" / "run"], "--out", "read-only")


def test_resume_of_damaged_run_json_is_named(done_run, tmp_path, capsys):
    for name, text in [("truncated", '{"scene": "fault", "par'), ("no_params", '{"scene": "fault", "until": 30}')]:
        d = tmp_path / name
        shutil.copytree(done_run, d)
        (d / "run.json").write_text(text)
        _refused(capsys, ["resume", d, "--until", "20"], "run.json")
    d = tmp_path / "no_state"
    shutil.copytree(done_run, d)
    shutil.rmtree(d / "state")
    _refused(capsys, ["resume", d, "--until", "20"], "state", "missing")


@pytest.mark.parametrize("kwargs, name", [
    (dict(kn=0), "kn"), (dict(thermal_speed=-1), "thermal_speed"), (dict(width=0.01), "width"),
    (dict(compress_time=-1), "compress_time"), (dict(prestretch=100), "prestretch"),
    (dict(relax_time=float("nan")), "relax_time"), (dict(record_every=True), "record_every"),
])
def test_bad_fault_parameters_are_named(kwargs, name):
    with pytest.raises((gf.InvalidParameterError, gf.InvalidTypeError), match=f"`{name}`"):
        gf.Fault(**{**TINY, **kwargs})


def test_system_arguments_are_named():
    pos = np.array([[5, 5, 5.0], [5, 5, 6.2]])
    bad = pos.copy()
    bad[1, 0] = np.nan
    cases = [
        (lambda: gf.System(bad, lx=10, ly=10), "`positions`: entry [1, 0]"),
        (lambda: gf.System(pos, lx=10, ly=10, omegas=np.full((2, 3), np.nan)), "`omegas`"),
        (lambda: gf.System(pos, lx=10, ly=10, velocities=np.full((2, 3), np.inf)), "`velocities`"),
        (lambda: gf.System(pos, lx=10, ly=10, z_bounds=(0.0, 6.0)), "grain 1 starts at z = 6.2"),
    ]
    s = gf.System(pos, lx=10, ly=10, bodies=[gf.Body(np.array([[1, 1, 1.0]]))])
    cases += [
        (lambda: s.set_law(0, "w", gf.Fixed()), "`axis`"),
        (lambda: s.set_law(-1, "x", gf.Fixed()), "`b`"),
        (lambda: s.body(-1), "`b`"),
        (lambda: s.record(["time"], every=-1), "`every`"),
        (lambda: s.run(until=float("nan")), "`until`"),
        (lambda: s.set_velocities(np.full((2, 3), np.nan)), "`velocities`"),
    ]
    for call, needle in cases:
        with pytest.raises(gf.InvalidParameterError) as exc:
            call()
        assert needle in str(exc.value)


@pytest.mark.parametrize("option,text", [("--leads", "4,-1"), ("--alphas", "0.01,nan"), ("--omegas", "0"),
                                         ("--omegas", "1pi:inf:4"), ("--omegas", "1:2:x"), ("--taus", "inf")])
def test_replica_grids_refuse_nonsense_values(option, text):
    from granfault.replicas.cli import parse_values

    with pytest.raises(gf.InvalidParameterError, match=f"`{option}`"):
        parse_values(text, option)
    assert parse_values("1,0.5pi,1:4:3", option)[:2] == (1.0, 0.5 * math.pi)


def test_progress_eta_of_a_resumed_run_extrapolates_this_process_only(monkeypatch):
    """A run resumed at t = 70 of 100 that reached t = 80 after 10 s has 20 s to go, not 2.5 s."""
    import io

    from granfault.cli import progress

    clock = iter([0.0, 10.0])
    monkeypatch.setattr(progress.time, "perf_counter", lambda: next(clock))
    out = io.StringIO()
    bar = progress.Progress(100.0, start_at=70.0, stream=out)
    bar.update(80.0)
    assert "t = 80.0 / 100.0 (80.0%)" in out.getvalue() and out.getvalue().endswith("ETA 0m20s")
