"""Slip detector on synthetic staircases with known events; catalogue tables and figures.

The synthetic fault: the plate is still except during slips, each a half-sine velocity pulse
v(t) = (pi S / 2T) sin(pi (t - t0) / T) on [t0, t0 + T] of size S; Gaussian noise of standard
deviation ``noise * V`` is added to plate_vx and integrated into plate_x; the spring gives
sigma = (V t - x) / (Lx Ly) with k_d = 1, Lx = Ly = 10, and P = 1 so friction = sigma.
"""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import polars as pl
import pytest

from granfault.errors import InvalidParameterError, InvalidTypeError
from granfault.fault import (
    detect_slips,
    empty_catalogue,
    gutenberg_richter,
    slip_criterion,
)
from granfault.fault.plots import fault_figures, plot_friction, plot_size_distribution, plot_staircase
from granfault.fault.slips import SLIP_SCHEMA
from granfault.tables import read_parquet, write_parquet

V = 0.01
AREA = 100.0
DT = 0.05  # recording interval of the synthetic series


def staircase(events, t_end, *, t_begin=0.0, noise=0.0, seed=0):
    """Synthetic fault series; ``events`` = [(t0, T, S), ...] half-sine slips."""
    rng = np.random.default_rng(seed)
    t = np.arange(t_begin, t_end, DT)
    vx = np.zeros_like(t)
    x = np.zeros_like(t)
    for t0, T, S in events:
        phase = np.clip((t - t0) / T, 0.0, 1.0)
        inside = (t > t0) & (t < t0 + T)
        vx += np.where(inside, np.pi * S / (2 * T) * np.sin(np.pi * phase), 0.0)
        x += S * (1 - np.cos(np.pi * phase)) / 2
    dv = noise * V * rng.standard_normal(len(t))
    vx += dv
    x += np.cumsum(dv) * DT
    sigma = (V * t - x) / AREA
    return pl.DataFrame({"t": t, "plate_x": x, "plate_vx": vx, "shear_stress": sigma,
                         "friction": sigma, "pressure": np.ones_like(t)})


EVENTS = [(50.0, 1.0, 0.05), (150.0, 0.8, 0.02), (300.0, 30.0, 10.0), (500.0, 1.5, 0.08)]
T_TOL = 3 * DT  # start/end within 3 samples: 1 for bracketing, the rest for the v_off crossing


def test_known_events_recovered_with_noise():
    ts = staircase(EVENTS, 700.0, noise=0.15, seed=1)
    cat = detect_slips(ts)
    assert cat.height == len(EVENTS)
    assert cat["kind"].to_list() == ["micro", "micro", "large", "micro"]
    assert cat["complete"].all()
    assert cat["event"].to_list() == [0, 1, 2, 3]
    for row, (t0, T, S) in zip(cat.iter_rows(named=True), EVENTS):
        assert abs(row["t_start"] - t0) <= T_TOL
        assert abs(row["t_end"] - (t0 + T)) <= T_TOL
        assert row["duration"] == pytest.approx(row["t_end"] - row["t_start"])
        assert row["size"] == pytest.approx(S, rel=0.02, abs=5e-4)
        assert row["peak_velocity"] == pytest.approx(np.pi * S / (2 * T), rel=0.05)
        # stress released: the slip minus the drive advance during it
        drop = (S - V * row["duration"]) / AREA
        assert row["stress_drop"] == pytest.approx(drop, rel=0.05, abs=1e-5)
        assert row["friction_before"] == pytest.approx((V * t0 - sum(
            e[2] for e in EVENTS if e[0] < t0)) / AREA, abs=2e-4)
        assert row["friction_before"] - row["friction_after"] == pytest.approx(
            row["stress_drop"])


def test_dip_inside_a_slip_is_merged_unless_merge_gap_is_small():
    # two pulses 0.5 time units apart: one slip with the default merge_gap = 2
    ts = staircase([(300.0, 10.0, 3.0), (310.5, 10.0, 3.0)], 400.0, noise=0.05)
    merged = detect_slips(ts)
    assert merged.height == 1
    assert merged["size"][0] == pytest.approx(6.0, rel=0.01)
    assert merged["t_end"][0] == pytest.approx(320.5, abs=T_TOL)
    split = detect_slips(ts, merge_gap=0.1)
    assert split["size"].to_list() == pytest.approx([3.0, 3.0], rel=0.01)


def test_unfinished_events_are_flagged():
    ts = staircase(EVENTS, 310.0, noise=0.05)  # ends 10 time units into the large slip
    cat = detect_slips(ts)
    assert cat["complete"].to_list() == [True, True, False]
    last = cat.row(2, named=True)
    assert last["t_end"] == pytest.approx(ts["t"][-1])
    expected = 10.0 * (1 - np.cos(np.pi * (ts["t"][-1] - 300.0) / 30.0)) / 2
    assert last["size"] == pytest.approx(expected, rel=0.01)
    assert last["kind"] == "large"
    # a record that starts in the middle of a slip
    late = staircase(EVENTS, 700.0, t_begin=310.0, noise=0.05)
    cat = detect_slips(late)
    assert cat["complete"].to_list() == [False, True]
    assert cat["t_start"][0] == pytest.approx(310.0)


def test_empty_series_and_quiet_series_give_empty_catalogue():
    ts = staircase(EVENTS, 700.0)
    for frame in (ts.head(0), staircase([], 500.0, noise=0.15)):
        cat = detect_slips(frame)
        assert cat.height == 0
        assert dict(cat.schema) == SLIP_SCHEMA


def test_creep_below_v_on_is_not_a_slip():
    ts = staircase([], 200.0).with_columns(pl.lit(0.8 * V).alias("plate_vx"))
    assert detect_slips(ts).height == 0
    assert detect_slips(ts, v_on=0.7 * V, v_off=0.5 * V).height == 1


def test_noisy_stick_needs_min_size():
    # stick noise with std 0.4 V crosses v_on = V: spurious tiny events, removed by min_size
    ts = staircase(EVENTS, 700.0, noise=0.4, seed=3)
    assert detect_slips(ts).height > len(EVENTS)
    cat = detect_slips(ts, min_size=0.005)
    assert cat.height == len(EVENTS)
    assert cat["size"].to_list() == pytest.approx([e[2] for e in EVENTS], rel=0.05, abs=2e-3)


def test_min_duration_and_large_size():
    ts = staircase(EVENTS, 700.0)
    assert detect_slips(ts, min_duration=5.0)["kind"].to_list() == ["large"]
    assert detect_slips(ts, large_size=0.03)["kind"].to_list() == ["large", "micro", "large",
                                                                  "large"]


@pytest.mark.parametrize("kwargs", [
    dict(v_on=-0.01), dict(v_off=0.02), dict(merge_gap=-1.0), dict(min_size=np.nan),
    dict(large_size=0.0), dict(drive_velocity=0.0),
])
def test_bad_thresholds_raise(kwargs):
    with pytest.raises(InvalidParameterError):
        detect_slips(staircase(EVENTS, 100.0), **kwargs)


def test_bad_series_raise():
    ts = staircase(EVENTS, 100.0)
    with pytest.raises(InvalidParameterError, match="plate_vx"):
        detect_slips(ts.drop("plate_vx"))
    with pytest.raises(InvalidParameterError, match="increasing"):
        detect_slips(ts.reverse())
    with pytest.raises(InvalidParameterError, match="NaN"):
        detect_slips(ts.with_columns(pl.lit(float("nan")).alias("friction")))
    with pytest.raises(InvalidTypeError):
        detect_slips(ts.to_dict())


def test_only_used_columns_are_required():
    ts = staircase(EVENTS, 700.0).select("t", "plate_x", "plate_vx", "shear_stress", "friction")
    assert detect_slips(ts).height == len(EVENTS)


def test_catalogue_parquet_round_trip(tmp_path):
    crit = slip_criterion()
    cat = detect_slips(staircase(EVENTS, 700.0))
    path = write_parquet(cat, tmp_path / "slips.parquet", kind="slips",
                         metadata={"criterion": crit.as_dict(), "seed": 7})
    back, meta = read_parquet(path)
    assert back.equals(cat)
    assert meta["kind"] == "slips"
    assert meta["criterion"]["v_on"] == V and meta["criterion"]["v_off"] == 0.5 * V
    empty, _ = read_parquet(write_parquet(empty_catalogue(), tmp_path / "e.parquet",
                                          kind="slips"))
    assert dict(empty.schema) == SLIP_SCHEMA


def test_catalogue_feeds_gutenberg_richter():
    """Microslip sizes drawn from tau = 1.5 on [0.005, 0.5), plus 3 large slips every 1500."""
    rng = np.random.default_rng(11)
    n, tau, a, b = 400, 1.5, 0.005, 0.5
    u = rng.random(n)
    sizes = (a ** (1 - tau) + u * (b ** (1 - tau) - a ** (1 - tau))) ** (1 / (1 - tau))
    events = [(20.0 + 10.0 * i, 0.5 + 2 * s, s) for i, s in enumerate(sizes)]
    t_large = [1000.0, 2500.0, 4000.0]
    events = [e for e in events if all(not (tl - 5 < e[0] < tl + 40) for tl in t_large)]
    events += [(tl, 30.0, 10.0) for tl in t_large]
    ts = staircase(sorted(events), 4100.0, noise=0.1, seed=5)
    cat = detect_slips(ts)
    assert cat.height == len(events)
    gr = gutenberg_richter(cat, s_min=0.006)
    assert gr.large.count == 3
    assert gr.large.mean_recurrence == pytest.approx(1500.0, abs=2 * DT)
    assert gr.large.mean_size == pytest.approx(10.0, rel=0.01)
    assert abs(gr.fit.tau - tau) < 3 * gr.fit.tau_err
    assert gr.fit.s_max == 0.5


def test_fault_figures_write_pngs(tmp_path):
    ts = staircase(EVENTS + [(600.0, 20.0, 5.0)], 700.0, noise=0.1)
    cat = detect_slips(ts)
    paths = fault_figures(ts, cat, tmp_path / "figs")
    assert [p.name for p in paths] == ["staircase.png", "friction.png",
                                       "size_distribution.png"]
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    quiet = staircase([], 100.0)
    assert [p.name for p in fault_figures(quiet, detect_slips(quiet), tmp_path / "q")] == [
        "staircase.png", "friction.png"]


def test_plot_functions_return_figures_with_marks():
    import matplotlib.pyplot as plt

    ts = staircase(EVENTS, 700.0)
    cat = detect_slips(ts)
    ax = plot_staircase(ts, cat).axes[0]
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels == ["top plate", "micro slips (3)", "large slips (1)"]
    assert len(ax.patches) == 1  # the shaded large slip
    assert plot_friction(ts).axes[0].get_ylabel() == r"friction $\sigma/P$"
    gr = gutenberg_richter(cat, s_min=0.01)
    ax = plot_size_distribution(gr.distribution, gr.fit, large_size=0.5).axes[0]
    assert ax.get_xscale() == "log"
    assert plt.get_fignums() == []  # the library draws outside pyplot
    plt.close("all")
