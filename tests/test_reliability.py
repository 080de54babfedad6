"""Issue 23: run directories, signals, validation and round trips (each test fails on be837af)."""

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import TINY_FAULT

import granfault as gf
from granfault.cli import main, rundir
from granfault.tables import read_metadata

TINY = {k: v for k, v in TINY_FAULT.items() if k != "seed"}
# the tiny preset with a long preparation (~1.5 s), so a signal can land inside it
SLOW_PREP = {**TINY, "compress_time": 200.0, "thermalize_time": 200.0, "relax_time": 200.0}


@pytest.fixture
def tiny_preset(monkeypatch):
    from granfault.fault import cli as fault_cli
    monkeypatch.setitem(fault_cli.PRESETS, "tiny", {"params": TINY, "until": 30.0})


def _cli(*args) -> int:
    return main([str(a) for a in args])


def _spawn(argv: list[str], preset: dict) -> subprocess.Popen:
    """`granfault ARGV` in a child process, with the preset ``tiny`` set to ``preset``."""
    code = ("import sys, granfault.fault.cli as c; from granfault.cli import main; "
            f"c.PRESETS['tiny'] = {{'params': {preset!r}, 'until': 30.0}}; sys.exit(main(sys.argv[1:]))")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    return subprocess.Popen([sys.executable, "-c", code, *map(str, argv)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(cond, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while not cond():
        if proc.poll() is not None:
            raise AssertionError(f"the run ended early (rc {proc.returncode}): {proc.stderr.read()}")
        if time.monotonic() > end:
            proc.kill()
            raise AssertionError("timed out")
        time.sleep(0.02)


def _checkpoint_time(out: Path) -> float:
    try:
        return json.loads((out / "manifest.json").read_text())["time"]
    except (OSError, ValueError, KeyError):
        try:  # format 1 (be837af): run.json's time
            return json.loads((out / "run.json").read_text()).get("time", -1.0)
        except (OSError, ValueError):
            return -1.0


# ---- finding 1: a checkpoint is one atomic step ----------------------------------------------

def test_failure_between_checkpoint_files_leaves_a_resumable_directory(tmp_path, tiny_preset, monkeypatch):
    straight, split = tmp_path / "straight", tmp_path / "split"
    assert _cli("run", "fault", "--preset", "tiny", "--out", straight, "--quiet", "--threads", 1) == 0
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
        rc = _cli("run", "fault", "--preset", "tiny", "--out", split, "--quiet", "--threads", 1, "--checkpoint", 0)
    except OSError:
        rc = None
    monkeypatch.setattr(os, "replace", real_replace)
    assert rc == 2 and len(calls) == 2
    assert _cli("resume", split, "--quiet", "--threads", 1) == 0
    a, b = rundir.open_checkpoint(straight), rundir.open_checkpoint(split)
    assert a.series.equals(b.series) and a.state == b.state
    assert (split / "slips.parquet").is_file()


def test_format_1_directory_ahead_of_its_state_is_repaired(tmp_path, tiny_preset):
    """What be837af left behind after a failure between its two writes still resumes."""
    from granfault.tables import write_parquet

    straight, old = tmp_path / "straight", tmp_path / "old"
    assert _cli("run", "fault", "--preset", "tiny", "--out", straight, "--quiet", "--threads", 1) == 0
    f = gf.Fault(**TINY)  # the preset's fault (seed 0)
    info = json.loads((straight / "run.json").read_text())
    old.mkdir()
    (old / "state.gfs").write_bytes(f._sim.to_bytes())   # the state at t = 0 ...
    g = f.clone()
    g.run(until=20.0)
    write_parquet(g.timeseries(), old / "timeseries.parquet", kind="timeseries")   # ... the series at t = 20
    (old / "run.json").write_text(json.dumps({**info, "status": "running", "time": 0.0}))
    assert _cli("resume", old, "--quiet", "--threads", 1) == 0
    a, b = rundir.open_checkpoint(straight), rundir.open_checkpoint(old)
    assert a.series.equals(b.series) and a.state == b.state
    assert not (old / "state.gfs").exists() and not (old / "timeseries.parquet").exists()


def test_damaged_part_or_state_is_refused_naming_what_is_missing(tmp_path, tiny_preset, capsys):
    out = tmp_path / "run"
    assert _cli("run", "fault", "--preset", "tiny", "--until", 12, "--out", out, "--quiet", "--threads", 1) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    part = out / manifest["parts"][0]["file"]
    part.write_bytes(part.read_bytes()[:-100])          # a half-written Parquet part
    assert _cli("resume", out, "--until", 20, "--quiet") == 2
    err = capsys.readouterr().err
    assert "does not match its checksum" in err and "Intact" in err and "Traceback" not in err
    part.unlink()
    assert _cli("resume", out, "--until", 20, "--quiet") == 2
    assert "is missing" in capsys.readouterr().err
    (out / manifest["state"]["file"]).unlink()
    (out / "manifest.json").unlink()
    assert _cli("resume", out, "--until", 20, "--quiet") == 2
    assert "holds no checkpoint" in capsys.readouterr().err


# ---- finding 3: a deleted time series is refused ------------------------------------------------

def test_resume_without_the_time_series_is_refused(tmp_path, tiny_preset, capsys):
    out = tmp_path / "run"
    assert _cli("run", "fault", "--preset", "tiny", "--until", 12, "--out", out, "--quiet", "--threads", 1) == 0
    (out / "timeseries.parquet").unlink(missing_ok=True)   # format 1
    shutil.rmtree(out / "timeseries", ignore_errors=True)  # format 2
    capsys.readouterr()
    assert _cli("resume", out, "--until", 20, "--quiet") == 2
    err = capsys.readouterr().err
    assert "is missing" in err and "slips" not in err


# ---- finding 7 and the bit-for-bit resume: signals ----------------------------------------------

def test_sigkill_mid_run_then_resume_is_bitwise_the_straight_run(tmp_path, tiny_preset):
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    assert _cli("run", "fault", "--preset", "tiny", "--until", 700, "--out", straight, "--quiet",
                "--threads", 1) == 0
    proc = _spawn(["run", "fault", "--preset", "tiny", "--until", 700, "--out", killed, "--quiet",
                   "--threads", 1, "--checkpoint", 0], TINY)
    _wait_for(lambda: _checkpoint_time(killed) > 0, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    t_kill = _checkpoint_time(killed)
    assert 0 < t_kill < 700
    assert _cli("resume", killed, "--quiet", "--threads", 2) == 0
    a, b = rundir.open_checkpoint(straight), rundir.open_checkpoint(killed)
    assert a.series.equals(b.series) and a.state == b.state and a.time == b.time
    assert len(a.series) == 7000
    from granfault.tables import read_parquet
    sa, sb = read_parquet(straight / "slips.parquet")[0], read_parquet(killed / "slips.parquet")[0]
    ga, gb = read_parquet(straight / "gutenberg.parquet")[0], read_parquet(killed / "gutenberg.parquet")[0]
    assert sa.equals(sb) and ga.equals(gb)


def test_sigterm_writes_a_final_checkpoint_and_a_partial_catalogue(tmp_path):
    out = tmp_path / "run"
    proc = _spawn(["run", "fault", "--preset", "tiny", "--until", 100000, "--out", out, "--quiet",
                   "--threads", 1, "--checkpoint", 1000], TINY)
    _wait_for(lambda: (out / "manifest.json").is_file() or (out / "state.gfs").is_file(), proc)
    time.sleep(1.5)  # well into the first chunk, far from the next checkpoint
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 143
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "terminated" and _checkpoint_time(out) > 0
    meta = read_metadata(out / "slips.parquet")
    assert meta["partial"] is True and meta["time"] == pytest.approx(_checkpoint_time(out))
    assert read_metadata(out / "gutenberg.parquet")["partial"] is True


def test_unstable_run_writes_a_partial_catalogue(tmp_path, tiny_preset, monkeypatch):
    from granfault.fault.scene import Fault

    real_run = Fault.run

    def run(self, *, until):  # the engine's instability, injected after some recorded time
        real_run(self, until=min(until, 20.0))
        raise gf.InstabilityError("non-finite velocity", step=self.step, particle=0, reason="nan")

    monkeypatch.setattr(Fault, "run", run)
    out = tmp_path / "run"
    assert _cli("run", "fault", "--preset", "tiny", "--out", out, "--quiet", "--threads", 1) == 3
    meta = read_metadata(out / "slips.parquet")
    assert meta["partial"] is True and meta["status"].startswith("unstable") and meta["time"] == pytest.approx(20)


def test_ctrl_c_during_preparation_leaves_a_resumable_directory(tmp_path):
    out = tmp_path / "run"
    proc = _spawn(["run", "fault", "--preset", "tiny", "--until", 5, "--out", out, "--threads", 1], SLOW_PREP)
    _wait_for(lambda: "preparing" in (proc.stdout.readline() or ""), proc)
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=60) == 130
    assert json.loads((out / "run.json").read_text())["status"] == "preparing"
    proc = _spawn(["resume", out, "--quiet", "--threads", 1], SLOW_PREP)
    assert proc.wait(timeout=120) == 0, proc.stderr.read()
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "done" and rundir.open_checkpoint(out).time == pytest.approx(5.0)
