"""Scan driver: tables, determinism local vs Dask, run directories, the CLI, bad input."""

import math
from dataclasses import asdict

import numpy as np
import polars as pl
import pytest
from test_replicas import SLIPPY

import granfault as gf
from granfault.cli import main, rundir
from granfault.errors import InvalidParameterError
from granfault.replicas import scan as S
from granfault.sweep import dask_client
from granfault.tables import read_parquet, write_parquet

GRID = S.ResponseGrid(kinds=("P+", "P-", "sigma+", "sigma-"), alphas=(0.0, 0.02), omegas=(2 * math.pi, 6 * math.pi),
                      taus=(1.0,))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A run directory of the slippy tiny fault to t = 45 (one complete slip, t_s ≈ 15.8 to 25.8)."""
    from granfault.cli import rundir
    from granfault.fault import cli as fault_cli

    out = rundir.create(tmp_path_factory.mktemp("run") / "tiny")
    f = gf.Fault(**SLIPPY)
    info = {"scene": "fault", "preset": "test", "params": asdict(f.params), "until": 45.0,
            "preparation": f.preparation, "status": "running"}
    f.run(until=45.0)
    fault_cli._checkpoint(f, rundir.RunDir(out), info, rundir.SignalGuard())
    fault_cli._finish(f, out, info, figures=False)
    return out


@pytest.fixture(scope="module")
def points(run_dir):
    slips = read_parquet(run_dir / "slips.parquet")[0]
    slip = S.slip_info(slips, 0)
    assert slip["complete"] and slip["t_s"] > 10
    pts, info = S.states_from_run(run_dir, S.branch_times(slip["t_s"], [1.0, 4.0, 9.0]), threads=2, progress=False)
    return pts, info, slip


def _scan(points, client=None, threads=2):
    pts, info, slip = points
    return S.scan_response(pts, params=gf.fault.params_from_dict(info["params"]), preparation=info["preparation"],
                           grid=GRID, slip=slip, threads=threads, client=client)


def test_response_table_rows_ids_and_physics(points):
    df = _scan(points)
    _pts, _info, _slip = points
    n = len(GRID.perturbations())
    assert df.height == 3 * n and df.columns == list(S.RESPONSE_SCHEMA)
    assert df["replica"].to_list() == list(range(3 * n))
    assert np.allclose(df["lead"], df["t_s"] - df["t"]) and set(np.round(df["lead"], 6)) == {1.0, 4.0, 9.0}
    zero = df.filter(pl.col("alpha") == 0)
    assert (zero["dx"] == 0.0).all() and zero["response"].is_nan().all()
    live = df.filter(pl.col("alpha") > 0)
    assert (live["dx"] != 0).all()
    pi = live.filter(pl.col("response_name") == "Pi")
    assert np.allclose(pi["response"], pi["dx"] / (pi["alpha"] * 1.0))
    sg = live.filter(pl.col("response_name") == "Sigma")
    assert np.allclose(sg["response"], sg["dx"] / (sg["alpha"] * sg["sigma_t"]))
    # the reference replica of one branch point is shared: x_ref is the same on every row
    assert df.group_by("t").agg(pl.col("x_ref").n_unique())["x_ref"].max() == 1
    # tables do not depend on the engine's thread count
    assert _scan(points, threads=1).equals(df)


def test_dask_and_local_scans_give_identical_tables(points, tmp_path):
    pytest.importorskip("distributed")
    local = _scan(points)
    client = dask_client("local", n_workers=2)
    try:
        remote = _scan(points, client=client, threads=1)
        pts, info, slip = points
        chi_remote = S.scan_susceptibility(pts[:2], params=gf.fault.params_from_dict(info["params"]),
                                           preparation=info["preparation"], alphas=[0.01], slip=slip, client=client)
    finally:
        client.close()
        client.cluster.close()
    assert remote.equals(local)
    # and through Parquet, bit for bit
    write_parquet(local, tmp_path / "a.parquet", kind="response_scan", metadata={"backend": "local"})
    write_parquet(remote, tmp_path / "b.parquet", kind="response_scan", metadata={"backend": "dask"})
    assert read_parquet(tmp_path / "a.parquet")[0].equals(read_parquet(tmp_path / "b.parquet")[0])
    chi_local = S.scan_susceptibility(pts[:2], params=gf.fault.params_from_dict(info["params"]),
                                      preparation=info["preparation"], alphas=[0.01], slip=slip, threads=2)
    assert chi_remote.equals(chi_local)


def test_states_from_run_are_cached_and_checked(run_dir, points):
    pts, _info, _slip = points
    cached = sorted((run_dir / "branch_states").glob("*.gfs"))
    assert len(cached) == 3
    again, _ = S.states_from_run(run_dir, [p.t for p in pts], progress=False)
    assert [p.state for p in again] == [p.state for p in pts]
    # a recording that disagrees with the re-run is detected
    f = gf.Fault(**SLIPPY)
    ts = rundir.read_timeseries(run_dir)
    bad = ts.with_columns(pl.when((pl.col("t") - 20.0).abs() < 1e-9).then(pl.col("plate_x") + 1e-12)
                          .otherwise(pl.col("plate_x")).alias("plate_x"))
    with pytest.raises(InvalidParameterError, match="does not reproduce"):
        S.branch_states(f, [20.0], check=bad)


def test_scan_bad_inputs(points):
    pts, info, _slip = points
    cat = pl.DataFrame({"t_start": [10.0], "size": [1.0], "kind": ["large"], "complete": [True]})
    with pytest.raises(InvalidParameterError, match=r"`slip`: index 3 is not in the catalogue.*0\.\.0"):
        S.slip_info(cat, 3)
    with pytest.raises(InvalidParameterError, match="`slip`"):
        S.slip_info(cat, -1)
    with pytest.raises(InvalidParameterError, match="`leads`"):
        S.branch_times(10.0, [0.0, 1.0])
    with pytest.raises(InvalidParameterError, match="`leads`"):
        S.branch_times(10.0, [20.0])
    with pytest.raises(InvalidParameterError, match="`kinds`"):
        S.ResponseGrid(kinds=("drop",), omegas=(1.0,))
    with pytest.raises(InvalidParameterError, match="`alpha`"):
        S.ResponseGrid(alphas=(-0.1,), omegas=(1.0,))
    with pytest.raises(InvalidParameterError, match="`omega`"):
        S.ResponseGrid(omegas=(0.0,))
    with pytest.raises(InvalidParameterError, match="`tau`"):
        S.ResponseGrid(omegas=(1.0,), taus=(-1.0,))
    # under-resolved frequencies are refused before anything runs
    params = gf.fault.params_from_dict(info["params"])
    fast = S.ResponseGrid(kinds=("P+",), omegas=(2 * math.pi / (3 * params.dt),), taus=(1.0,))
    with pytest.raises(InvalidParameterError, match="3 time steps"):
        S.scan_response(pts, params=params, preparation=info["preparation"], grid=fast)


def test_cli_scans_and_figures(run_dir, tmp_path, capsys):
    out = tmp_path / "resp.parquet"
    rc = main(["scan", "response", str(run_dir), "--slip", "0", "--leads", "1,4,9", "--omegas", "1pi:8pi:3",
               "--alphas", "0.02", "--taus", "1", "--threads", "2", "--out", str(out), "--quiet"])
    assert rc == 0
    df, meta = read_parquet(out)
    assert df.height == 3 * 4 * 3 and meta["kind"] == "response_scan" and meta["slip"]["slip"] == 0
    assert meta["seed"] == SLIPPY["seed"] and 0 < meta["omega_af_measured"] and meta["omega_af_eq41"] > 0
    rc = main(["scan", "susceptibility", str(run_dir), "--slip", "0", "--leads", "1,9", "--alphas", "0.01,0.02",
               "--out", str(tmp_path / "chi.parquet"), "--quiet"])
    assert rc == 0
    chi, meta = read_parquet(tmp_path / "chi.parquet")
    assert chi.height == 4 and (chi["chi"] > 0).all() and meta["rest"]["v_rest"] == 1e-4
    assert main(["figure", "response", str(out), "--out", str(tmp_path / "fig")]) == 0
    assert main(["figure", "susceptibility", str(tmp_path / "chi.parquet"), "--out", str(tmp_path / "fig")]) == 0
    assert main(["figure", "omega-max", str(out), "--out", str(tmp_path / "fig" / "wmax.png")]) == 0
    pngs = sorted(p.name for p in (tmp_path / "fig").glob("*.png"))
    assert pngs == ["resp_pi.png", "resp_selectivity.png", "resp_time_advance.png", "susceptibility.png",
                    "susceptibility_alpha.png", "wmax.png"]
    assert (tmp_path / "fig" / "wmax.csv").is_file()
    # the same scan from saved states (the cached branch states of the run directory)
    out2 = tmp_path / "resp_states.parquet"
    assert main(["scan", "response", str(run_dir), "--slip", "0", "--states", str(run_dir / "branch_states"),
                 "--omegas", "1pi:8pi:3", "--alphas", "0.02", "--taus", "1", "--out", str(out2), "--quiet",
                 "--no-measure-af"]) == 0
    by_states = read_parquet(out2)[0]
    assert set(np.round(by_states["lead"], 6)) >= {1.0, 4.0, 9.0}
    mine = by_states.filter(pl.col("lead").round(6).is_in([1.0, 4.0, 9.0])).drop("replica")
    assert mine.equals(df.drop("replica"))
    # a slip that is not in the catalogue: a clear error, exit code 2
    assert main(["scan", "response", str(run_dir), "--slip", "7", "--leads", "1", "--omegas", "2pi",
                 "--quiet"]) == 2
    assert "not in the catalogue" in capsys.readouterr().err
    assert main(["scan", "response", str(run_dir), "--slip", "0", "--leads", "1", "--omegas=-2pi",
                 "--quiet"]) == 2
    assert "`--omegas`" in capsys.readouterr().err  # refused with the option the user typed


def test_scan_slips_is_the_per_slip_scans_concatenated(points):
    pts, info, slip = points
    params = gf.fault.params_from_dict(info["params"])
    grid = S.ResponseGrid(kinds=("P-",), alphas=(0.02,), omegas=(2 * math.pi,), taus=(1.0,))
    one = S.scan_response(pts, params=params, preparation=info["preparation"], grid=grid, slip=slip, threads=2)
    other = dict(slip, slip=5)
    both = S.scan_slips([{"points": pts, "params": params, "preparation": info["preparation"], "slip": slip},
                         {"points": pts[:2], "params": params, "preparation": info["preparation"], "slip": other}],
                        grid=grid, threads=2)
    assert both.filter(pl.col("slip") == 0).equals(one)
    assert both.filter(pl.col("slip") == 5).drop("slip").equals(one.head(2).drop("slip"))


def test_select_slips():
    cat = pl.DataFrame({"t_start": [5.0, 30.0, 60.0, 90.0], "t_end": [8.0, 40.0, 62.0, 95.0],
                        "size": [0.1, 5.0, 0.2, 6.0], "kind": ["micro", "large", "micro", "large"],
                        "complete": [True, True, True, False]})
    assert S.select_slips(cat, "large") == [1]  # slip 3 is incomplete
    assert S.select_slips(cat, "all", max_lead=10.0) == [1, 2]  # slip 0 is too early for a lead of 10
    assert S.select_slips(cat, "micro", max_lead=10.0, min_gap=20.0) == []  # slip 2's branch points follow slip 1
    assert S.select_slips(cat, "0,2", t_max=50.0) == [0]
    assert S.select_slips(cat, "all", min_size=1.0) == [1]
    with pytest.raises(InvalidParameterError, match="`slips`"):
        S.select_slips(cat, "big")


def test_cli_multi_slip_scan_writes_the_analysis_tables(run_dir, tmp_path):
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    shutil.rmtree(copy / "branch_states", ignore_errors=True)
    out = tmp_path / "multi.parquet"
    rc = main(["scan", "response", str(copy), str(copy), "--slips", "all", "--leads", "1,4,9", "--kinds", "P-",
               "--omegas", "2pi,4pi,6pi", "--alphas", "0.005,0.02", "--taus", "1,1/omega_af", "--omega-af", "eq41",
               "--no-measure-af", "--cache-dir", str(tmp_path / "cache"), "--threads", "2", "--out", str(out),
               "--quiet"])
    assert rc == 0
    df, meta = read_parquet(out)
    assert sorted(meta["tau_readings"]) == ["1", "1/omega_af"]
    assert meta["tau_readings"]["1/omega_af"] == pytest.approx(1 / meta["omega_af_eq41_gap"])
    assert df["tau"].n_unique() == 2 and df["t_obs"].unique().to_list() == [0.0]
    assert len(meta["slips"]) == 2 * df.filter(pl.col("replica") == 0).height // 2
    assert (tmp_path / "cache" / f"seed{SLIPPY['seed']}").is_dir() and not (copy / "branch_states").exists()
    for suffix in ("linearity", "alpha_linear", "advance", "advance_stats", "selectivity"):
        assert (tmp_path / f"multi_{suffix}.csv").is_file()
    assert main(["figure", "response", str(out), "--out", str(tmp_path / "fig")]) == 0
    taus = sorted(df["tau"].unique().to_list())
    assert sorted(p.name for p in (tmp_path / "fig").glob("*.png")) == sorted(
        ["multi_time_advance.png"] + [f"multi_{what}_tau{t:.3g}.png" for t in taus for what in ("pi", "selectivity")])
    st = pl.read_csv(tmp_path / "multi_advance_stats.csv")
    assert {"mean", "sem", "n", "is_peak", "margin"} <= set(st.columns)


def test_series_params_and_runs(tmp_path):
    from conftest import TINY_FAULT

    from granfault.cli import rundir
    from granfault.fault.scene import FaultParams
    from granfault.replicas import series as SR

    base = FaultParams(width=10.0, kn=2000.0, seed=1)
    ps = SR.series_params(base, seeds=[1, 2])
    pairs = sorted({(p.width, p.kn) for p in ps})
    assert pairs == sorted({(5.0, 2000.0), (7.0, 2000.0), (10.0, 2000.0), (20.0, 2000.0), (10.0, 200.0),
                            (10.0, 8000.0), (10.0, 20000.0)})
    assert len(ps) == 14 and {p.seed for p in ps} == {1, 2}
    stiff = next(p for p in ps if p.kn == 20000.0)
    assert stiff.dt == pytest.approx(base.dt / math.sqrt(10)) and next(p for p in ps if p.kn == 200.0).dt == base.dt
    tiny = FaultParams(**{**TINY_FAULT, "seed": 3})
    two = SR.series_params(tiny, widths=(3.0,), kn_factors=(1.0, 2.0))
    dirs = SR.run_series(tmp_path, two, until=1.0, threads=2, progress=False)
    assert [d.name for d in dirs] == ["W3_kn2000_seed3", "W3_kn4000_seed3"]
    for d in dirs:
        _, info = rundir.read_run(d)
        assert info["status"] == "done" and info["time"] >= 1.0 and (d / "slips.parquet").is_file()
    assert SR.run_series(tmp_path, two, until=1.0, progress=False) == dirs  # finished runs are kept


def _synthetic_response(resonant: float | None) -> pl.DataFrame:
    """A response table of 3 slips × 2 leads × 5 ω: |Π| = 1 (plus a little slip-dependent scatter),
    and 10 at ω = ``resonant`` when given."""
    omegas = [0.5, 1.0, 2.0, 4.0, 8.0]
    rows = []
    for slip in range(3):
        for lead in (1.0, 20.0):
            for w in omegas:
                r = (10.0 if resonant is not None and w == resonant else 1.0) * (1 + 0.01 * slip)
                rows.append({"seed": 1, "slip": slip, "lead": lead, "kind": "P-", "alpha": 0.01, "omega": w,
                             "tau": 10.0, "t_obs": 0.0, "response": r, "dx": 0.01 * r})
    return pl.DataFrame(rows)


def test_pi_selectivity_finds_a_resonance_and_only_one():
    from granfault.replicas.response import pi_selectivity

    flat = pi_selectivity(_synthetic_response(None))
    assert set(flat["band"]) == {"near", "far"}
    assert np.allclose(flat["mean"], 1.0) and not flat["is_peak"].any()
    res = pi_selectivity(_synthetic_response(2.0))
    at = res.filter(pl.col("omega") == 2.0)
    assert at["is_peak"].all() and np.allclose(at["argmax_share"], 1.0)
    assert np.allclose(at["mean"], 10.0 / (14.0 / 5.0))  # q = |Π| / mean over the 5 ω
    # the signed excess over the ω-median: 0.01 × (10 − 1) × (1 + 0.01 slip), averaged over the 3 slips
    assert np.allclose(at["excess"], 0.09 * 1.01) and np.allclose(res.filter(pl.col("omega") != 2.0)["excess"], 0)
    assert not res.filter(pl.col("omega") != 2.0)["is_peak"].any()


def test_combine_pools_scans_of_several_seeds_and_refuses_a_scan_twice(points, tmp_path, capsys):
    df = _scan(points)
    _pts, info, slip = points
    meta = {"params": info["params"], "slips": [slip], "slip": slip}
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    write_parquet(df, a, kind="response_scan", metadata=meta)
    write_parquet(df.with_columns(pl.col("seed") + 1), b, kind="response_scan", metadata=meta)
    assert main(["figure", "response", str(a), str(b), "--combine", "both"]) == 0
    pooled, pmeta = read_parquet(tmp_path / "both.parquet")
    assert pooled.height == 2 * df.height and pooled.select(["seed", "slip"]).n_unique() == 2
    assert len(pmeta["slips"]) == 2 and pmeta["pooled_from"] == [str(a), str(b)]
    st = pl.read_csv(tmp_path / "both_advance_stats.csv")
    assert st["n"].unique().to_list() == [2]
    assert (tmp_path / "both_selectivity.png").is_file()
    assert main(["figure", "response", str(a), str(a), "--combine", "twice"]) != 0
    assert "the same (seed, slip, replica)" in capsys.readouterr().err


def test_free_mass_response_of_the_pulse_shape():
    from granfault.replicas.response import free_mass_response

    tau = 2.0
    # ωτ = 2π: the cosine integrates out, x = τ²/4; ωτ ≫ 1 tends to the same; ωτ ≪ 1 gives ω²τ⁴/48
    assert free_mass_response(math.pi, tau) == pytest.approx(tau**2 / 4)
    assert free_mass_response(1e4, tau) == pytest.approx(tau**2 / 4, rel=1e-6)
    assert free_mass_response(1e-3, tau) == pytest.approx(1e-6 * tau**4 / 48, rel=1e-4)
    # against direct quadrature of ∫₀^τ (τ − s)(1 − cos ωs)/2 ds
    s = np.linspace(0.0, tau, 200001)
    for w in (0.7, 3.0, 11.0):
        y = (tau - s) * (1 - np.cos(w * s)) / 2
        assert free_mass_response(w, tau) == pytest.approx(float(np.sum((y[1:] + y[:-1]) / 2) * (s[1] - s[0])),
                                                           rel=1e-8)


def test_selectivity_of_a_pure_kinematic_response_is_its_free_mass_profile():
    from granfault.replicas.response import free_mass_response, pi_selectivity

    df = _synthetic_response(None)
    kin = free_mass_response(df["omega"].to_numpy(), 0.7)
    df = df.with_columns(pl.Series("response", kin), pl.Series("dx", 0.01 * kin), pl.lit(0.7).alias("tau"))
    sel = pi_selectivity(df)
    assert np.allclose(sel["mean"], sel["q_free_mass"]) and sel["q_free_mass"].n_unique() > 1
