"""``granfault figure statistics``: the slip statistics of run directories (format 1 and 2)."""

import argparse
import json

import polars as pl
import pytest
from conftest import cli

from granfault.cli import rundir
from granfault.errors import InvalidParameterError
from granfault.fault.slips import SLIP_SCHEMA
from granfault.fault.statistics import slip_statistics
from granfault.fault.stats_cli import cmd_figure_statistics, run_catalogue
from granfault.tables import read_parquet, write_parquet

#: Columns the summary row must carry (the size fit, its tests and the bump).
SUMMARY = ["label", "n_events", "n_micro", "n_large", "tau", "tau_err", "s_min", "s_max", "n_fit", "p_bootstrap",
           "lr_exp_R", "lr_exp_p", "lr_lognormal_R", "lr_lognormal_p", "lr_lognormal_p_nested", "bump_position",
           "bump_position_err", "bump_event_fraction", "bump_slip_fraction", "note"]
QUANTITIES = ["size", "waiting_time", "waiting_time_large", "stress_drop"]


def _format_1_copy(run, old):
    """A format-1 directory (state.gfs + timeseries.parquet) holding what format-2 ``run`` holds."""
    ck = rundir.open_checkpoint(run)
    old.mkdir()
    (old / "state.gfs").write_bytes(ck.state)
    write_parquet(ck.series, old / "timeseries.parquet", kind="timeseries")
    info = json.loads((run / "run.json").read_text())
    (old / "run.json").write_text(json.dumps({**info, "status": "running"}))


def test_statistics_of_format_2_and_format_1_directories_and_their_pool(tmp_path, tiny_preset, capsys):
    run, old, out = tmp_path / "run", tmp_path / "old", tmp_path / "stats"
    # the tiny fault to t = 700 has two microslips (358.7 and 633.4)
    assert cli("run", "fault", "--preset", "tiny", "--until", 700, "--out", run, "--quiet", "--threads", 1) == 0
    _format_1_copy(run, old)
    cat2, how2 = run_catalogue(run)
    cat1, how1 = run_catalogue(old)
    assert how2.startswith("format 2") and how1.startswith("format 1")
    assert cat2.height >= 1 and cat2.schema == pl.Schema(SLIP_SCHEMA)
    assert cat2.equals(read_parquet(run / "slips.parquet")[0])  # the catalogue the run wrote
    assert cat1.equals(cat2)                                     # the time series gives the same slips
    before = sorted(p.name for p in run.rglob("*"))
    assert cli("figure", "statistics", run, old, "--label", "seed 0", "--label", "format 1", "--pool",
               "--min-tail", 2, "--bootstrap", 20, "--out", out) == 0
    assert sorted(p.name for p in run.rglob("*")) == before      # nothing written into a run directory
    assert "format 1: detected" in capsys.readouterr().out
    groups = {"seed-0": "seed 0", "format-1": "format 1", "pooled": "pooled"}
    for sub, label in groups.items():
        for name in ("summary.csv", "tails.csv", "statistics.png"):
            assert (out / sub / name).stat().st_size > 0, (sub, name)
        row = pl.read_csv(out / sub / "summary.csv")
        assert row.height == 1 and set(SUMMARY) <= set(row.columns) and row["label"][0] == label
        tails = pl.read_csv(out / sub / "tails.csv")
        assert tails["quantity"].to_list() == QUANTITIES and tails["label"].unique().to_list() == [label]
        assert {"tau", "tau_err", "s_min", "s_max", "p_bootstrap", "lr_exp_p", "lr_lognormal_p", "n_excluded",
                "note"} <= set(tails.columns)
    summary = pl.read_csv(out / "summary.csv")
    assert summary["label"].to_list() == list(groups.values())
    assert summary.columns == slip_statistics(cat2, n_bootstrap=0).row().columns
    assert summary["n_events"].to_list() == [cat2.height, cat2.height, 2 * cat2.height]
    assert summary["n_catalogues"].to_list() == [1, 1, 2]
    same = [c for c in summary.columns if c != "label"]
    assert summary[0].select(same).equals(summary[1].select(same))  # format 1 = format 2
    assert pl.read_csv(out / "tails.csv").height == 3 * len(QUANTITIES)
    # --s-min fixes the fitted range of every group
    fixed = float(cat2.filter(pl.col("complete"))["size"].min()) * 0.9
    assert cli("figure", "statistics", run, "--s-min", fixed, "--min-tail", 2, "--bootstrap", 0, "--quiet",
               "--out", tmp_path / "fixed") == 0
    assert pl.read_csv(tmp_path / "fixed" / "summary.csv")["s_min"][0] == pytest.approx(fixed)


def _args(dirs, out, **kw):
    base = {"dirs": [str(d) for d in dirs], "label": None, "pool": False, "min_tail": 50, "bootstrap": 0, "s_min": None,
            "out": str(out), "quiet": True}
    return argparse.Namespace(**(base | kw))


def test_bad_options_are_refused_naming_the_option(tmp_path, capsys):
    a, b, out = tmp_path / "a", tmp_path / "b", tmp_path / "out"
    cases = [
        (_args([a, b], out, label=["only one"]), "`--label`"),
        (_args([a, b], out, label=["x y", "x-y"]), "`--label`"),       # the same output directory
        (_args([a, b], out, label=["pooled", "b"], pool=True), "`--label`"),
        (_args([a], out, pool=True), "`--pool`"),
        (_args([a, tmp_path / "a"], out), "`DIR`"),                    # twice
        (_args([a], out, min_tail=1), "`--min-tail`"),
        (_args([a], out, bootstrap=-1), "`--bootstrap`"),
        (_args([a], out, s_min=0.0), "`--s-min`"),
        (_args([tmp_path], out), "`DIR`"),                              # no run.json
    ]
    for args, name in cases:
        with pytest.raises(InvalidParameterError, match=name):
            cmd_figure_statistics(args)
    assert not out.exists()  # refused before anything was written
    assert cli("figure", "statistics", a, b, "--label", "x", "--out", out) == 2
    assert "`--label`" in capsys.readouterr().err
    for opt, value in (("--min-tail", 1), ("--bootstrap", -1)):
        with pytest.raises(SystemExit):
            cli("figure", "statistics", a, opt, value, "--out", out)
        assert opt in capsys.readouterr().err
