"""Property-based tests (issue 23): random parameters either run a few steps cleanly or raise the
package's documented exceptions — never another exception, a hang (per-test timeout) or a NaN
in a table. Example counts are in each ``settings``; together they take about a minute on 2 cores.
"""

import math
import warnings

import numpy as np
import polars as pl
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import granfault as gf
from granfault.block import BlockParams, simulate
from granfault.cli import main

#: What the package raises on purpose (InstabilityError and the parameter errors included).
DOCUMENTED = (gf.GranfaultError,)
FUZZ = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)


BAD_VALUES = st.sampled_from([0.0, -1.0, 1e-300, 1e300, math.nan, math.inf, -math.inf, True, "1"])


@st.composite
def params(draw, plausible: dict[str, st.SearchStrategy]) -> dict:
    """A parameter set drawn from ``plausible``, with (half the time) one to three fields replaced
    by a bad value (0, negative, tiny, huge, NaN, infinite, a bool, a string)."""
    kw = {k: draw(v) for k, v in plausible.items()}
    if draw(st.booleans()):
        for name in draw(st.lists(st.sampled_from(sorted(plausible)), min_size=1, max_size=3, unique=True)):
            kw[name] = draw(BAD_VALUES)
    return kw


def ran(kind: str) -> None:
    event(kind)


def _no_nan(df: pl.DataFrame, where: str) -> None:
    for c in df.columns:
        if df[c].dtype.is_float():
            assert not df[c].is_nan().any(), f"NaN in column {c} of {where}"


def _attempt(build):
    """``build()`` with warnings silenced: what it returns, or None when it raised one of the
    documented exceptions. Either outcome is counted as a hypothesis event."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            out = build()
        except DOCUMENTED as exc:
            ran(type(exc).__name__)
            return None
    ran("ran")
    return out


@pytest.mark.timeout(90)
@settings(FUZZ, max_examples=25)
@given(kw=params({"lx": st.floats(2.0, 6.0), "ly": st.floats(2.0, 6.0), "width": st.floats(0.5, 3.0),
                  "kn": st.floats(200, 1e4), "pressure": st.floats(0.1, 3), "restitution": st.floats(0.1, 1),
                  "mu": st.floats(0, 1), "compress_time": st.floats(0.5, 4), "thermalize_time": st.floats(0, 4),
                  "relax_time": st.floats(0, 4), "kick_interval": st.floats(0.01, 3),
                  "thermal_speed": st.floats(0, 1), "prestretch": st.floats(0, 2),
                  "dt": st.one_of(st.none(), st.floats(1e-3, 5e-3))}))
def test_fault_parameters(kw):
    def build():
        f = gf.Fault(**kw)
        f.steps(20)
        return f

    f = _attempt(build)
    if f is not None:
        _no_nan(f.timeseries(), "the fault's time series")


@pytest.mark.timeout(90)
@settings(FUZZ, max_examples=12)
@given(kw=params({"lx": st.floats(3.0, 6.0), "n_grains": st.integers(1, 40), "gravity": st.floats(0.2, 2),
                  "kn": st.floats(500, 1e4), "restitution": st.floats(0.1, 1), "amplitude": st.floats(0, 1),
                  "frequency": st.floats(0.1, 5), "settle_time": st.floats(0.5, 3),
                  "quench_interval": st.floats(0.1, 2),
                  "preload_time": st.floats(0, 2), "probe": st.sampled_from([None, "cross", "vane"])}))
def test_bed_parameters(kw):
    def build():
        bed = gf.ShakenBed(**kw)
        bed.record(["time", "ke_trans", "max_overlap"], every=5)
        bed.steps(20)
        return bed

    bed = _attempt(build)
    if bed is not None:
        _no_nan(bed.recorded(), "the bed's recorder")


@pytest.mark.timeout(60)
@settings(FUZZ, max_examples=60)
@given(kw=params({"lx": st.floats(2.0, 8.0), "radius": st.floats(0.2, 0.6), "dt": st.one_of(st.none(),
                  st.floats(1e-4, 1e-2)), "gravity": st.floats(0, 2), "skin": st.floats(0.05, 0.5),
                  "max_overlap": st.floats(0.05, 0.5), "seed": st.integers(0, 3)}),
       n=st.integers(0, 12), speed=st.floats(-2, 2), zlo=st.one_of(st.none(), st.floats(-2, 2)),
       every=st.integers(-1, 5), with_body=st.booleans(), nan_at=st.one_of(st.none(), st.integers(0, 11)))
def test_system_arguments(kw, n, speed, zlo, every, with_body, nan_at):
    rng = np.random.default_rng(0)
    box = kw["lx"] if isinstance(kw["lx"], float) and math.isfinite(kw["lx"]) and 2 <= kw["lx"] < 100 else 4.0
    pos = rng.uniform(0, box, (n, 3))
    if nan_at is not None and nan_at < n:
        pos[nan_at, 1] = math.nan
    vel = np.full((n, 3), speed)
    bodies = [gf.Body(np.array([[box / 2, box / 2, -1.0]]), z=gf.Vibration(amplitude=0.1, frequency=1.0))] \
        if with_body else []
    def build():
        s = gf.System(pos, ly=kw["lx"], velocities=vel, z_bounds=None if zlo is None else (zlo, box + 5),
                      bodies=bodies, **kw)
        s.record(["time", "ke_trans", "max_overlap"], every=every)
        s.steps(30)
        return s

    s = _attempt(build)
    if s is not None:
        _no_nan(s.recorded(), "the system's recorder")


@pytest.mark.timeout(60)
@settings(FUZZ, max_examples=40)
@given(kw=params({"k_n": st.floats(10, 1e4), "gamma_n": st.floats(0, 20), "mu_s": st.floats(0, 1),
                  "amp": st.floats(0, 1), "freq": st.floats(0.1, 5), "v_d": st.floats(1e-3, 0.1)}),
       run_kw=params({"dt": st.floats(1e-4, 1e-2), "t_end": st.floats(0.1, 5)}),
       model=st.sampled_from(["A", "B", "C", "D"]), scheme=st.sampled_from(["event", "fixed"]))
def test_block_models(kw, run_kw, model, scheme):
    run = _attempt(lambda: simulate(BlockParams(model=model, **kw), t_transient=0.0, scheme=scheme,
                                    record_every=10, **run_kw))
    if run is None:
        return
    _no_nan(run.trajectory, "the block's trajectory")
    assert all(not (isinstance(v, float) and math.isnan(v)) for v in run.summary.values()), run.summary


NUMBER_TEXT = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                        st.integers(-3, 5).map(str), st.sampled_from(["", "abc", "1e400", "-0", "nan", "inf"]))


@pytest.mark.timeout(120)
@settings(FUZZ, max_examples=15)
@given(until=NUMBER_TEXT, checkpoint=NUMBER_TEXT, threads=NUMBER_TEXT)
def test_cli_numeric_options(tmp_path_factory, until, checkpoint, threads):
    from conftest import TINY_FAULT

    from granfault.fault import cli as fault_cli

    fault_cli.PRESETS["fuzz"] = {"params": {k: v for k, v in TINY_FAULT.items() if k != "seed"}, "until": 1.0}
    try:
        u = float(until)
        if math.isfinite(u) and u > 3.0:  # keep the runs short: the property is about refusing bad input
            until = "3"
    except ValueError:
        pass
    out = tmp_path_factory.mktemp("cli") / "run"
    try:
        rc = main(["run", "fault", "--preset", "fuzz", f"--until={until}", f"--checkpoint={checkpoint}",
                   f"--threads={threads}", "--out", str(out), "--quiet"])
    except SystemExit as exc:  # the parser refused an option
        rc = exc.code
    finally:
        del fault_cli.PRESETS["fuzz"]
    assert rc in (0, 2)
    if rc == 0:
        info = (out / "run.json").read_text()
        assert "NaN" not in info and "Infinity" not in info
