"""Endogenous oscillations: correlation, spectrum, angles, rattlers, trajectories (review §4c–d)."""

import math

import numpy as np
import pytest
from conftest import TINY_FAULT

import granfault as gf
from granfault.endogenous import protocol as E
from granfault.endogenous import rattlers as R
from granfault.endogenous.orbits import axis_histogram, orbit_axes
from granfault.endogenous.trajectories import EDGE, choose_grains, orbits, trajectories
from granfault.endogenous.velocity_angles import angle_histogram, velocity_angles
from granfault.endogenous.velocity_correlation import (
    autocorrelation,
    detrend,
    relative_to_layers,
    spectral_peak,
    spectrum,
)


def _peaks(om, amp, floor):
    return [om[i] for i in range(1, len(om) - 1) if amp[i] > amp[i - 1] and amp[i] > amp[i + 1] and amp[i] > floor]


def test_spectrum_of_a_known_signal_peaks_at_its_frequencies():
    h = 0.02
    t = np.arange(2000) * h
    c = np.cos(1.5 * math.pi * t) + 0.3 * np.cos(6 * math.pi * t)
    om, amp = spectrum(c, h, omegas=np.linspace(0.1, 25, 2000))
    peaks = _peaks(om, amp, 0.05)
    assert len(peaks) == 2
    assert peaks[0] == pytest.approx(1.5 * math.pi, rel=0.01) and peaks[1] == pytest.approx(6 * math.pi, rel=0.01)
    # Hann-normalised: a constant gives 1 at ω = 0, a unit cosine 1/2 at its frequency
    assert spectrum(np.ones(500), h, omegas=np.array([0.0]))[1][0] == pytest.approx(1.0)
    assert amp.max() == pytest.approx(0.5, rel=0.02)
    # a slow quadratic drift on top does not move the peak once detrended
    om, amp = spectrum(detrend(c + 5e-5 * (t - 3) ** 2 * 50), h, omegas=om)
    assert spectral_peak(om, amp, band=(0.5 * math.pi, 10 * math.pi)) == pytest.approx(1.5 * math.pi, rel=0.01)
    # a maximum on the band's edge is no peak: a decaying C has a falling spectrum
    assert math.isnan(spectral_peak(*spectrum(np.exp(-t), h, omegas=om), band=(0.5 * math.pi, 10 * math.pi)))


def test_autocorrelation_is_one_at_equal_times_and_decays_for_noise():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(50, 400, 3))
    c = autocorrelation(v)
    assert c[0] == 1.0 and autocorrelation(v[:, :, 2:3])[0] == 1.0
    assert np.abs(c[1:]).max() < 0.2  # independent samples: |C| ~ 1/sqrt(3N)
    with pytest.raises(gf.InvalidParameterError, match="rest"):
        autocorrelation(np.zeros((3, 4, 3)))
    with pytest.raises(gf.InvalidParameterError, match="`v`"):
        autocorrelation(np.zeros((3, 4)))


def test_layer_reference_removes_a_shear_profile_and_keeps_the_oscillation():
    # grains in 10 layers: a growing shear flow v_x = γ(t) z plus a standing oscillation at 1.3π
    rng = np.random.default_rng(2)
    n, h = 1000, 0.02
    t = np.arange(n) * h
    z = rng.uniform(0, 10, 500)
    amp = rng.normal(size=(500, 3))
    amp -= amp.mean(axis=0)
    v = np.cos(1.3 * math.pi * t)[:, None, None] * amp[None]
    v[:, :, 0] += (0.2 + 0.5 * t)[:, None] * np.floor(z)[None]
    om = np.linspace(0.1, 20, 800)
    band = (0.5 * math.pi, 10 * math.pi)
    rel = relative_to_layers(v, z)
    peak = spectral_peak(*spectrum(detrend(autocorrelation(rel)), h, omegas=om), band=band)
    assert peak == pytest.approx(1.3 * math.pi, rel=0.02)
    assert abs(autocorrelation(rel)[-1]) < 1.5  # the global-mean C would grow like the shear flow
    assert abs(autocorrelation(v - v.mean(axis=1, keepdims=True))[-1]) > 4
    with pytest.raises(gf.InvalidParameterError, match="thickness"):
        relative_to_layers(v, z, thickness=0.0)
    with pytest.raises(gf.InvalidParameterError, match="`z`"):
        relative_to_layers(v, z[:10])


#: χ² with 17 degrees of freedom exceeded with probability 10⁻³ (tables): the tolerance.
CHI2_17_P001 = 40.79


def test_isotropic_field_gives_sin_theta_within_its_noise():
    rng = np.random.default_rng(1)
    v = rng.normal(size=(40000, 3))
    h = angle_histogram(velocity_angles(v), bins=18)
    expected = len(v) * h["isotropic"].to_numpy() * math.pi / 18  # counts per bin from sin θ / 2
    assert expected.sum() == pytest.approx(len(v))
    chi2 = float((((h["count"].to_numpy() - expected) ** 2) / expected).sum())
    assert chi2 < CHI2_17_P001
    # a field confined to the x–y plane is a spike at 90°, far from sin θ
    flat = angle_histogram(velocity_angles(v * [1, 1, 1e-3]), bins=18)
    assert flat["theta_deg"][int(np.argmax(flat["p"].to_numpy()))] == pytest.approx(90, abs=10)
    assert float((((flat["count"].to_numpy() - expected) ** 2) / expected).sum()) > 100 * CHI2_17_P001
    with pytest.raises(gf.InvalidParameterError, match="bins"):
        angle_histogram(np.array([10.0]), bins=0)


def test_orbit_axes_of_ellipses_with_known_orientation():
    # ellipses (semi-axes 2e-3 and 1e-3, period 0.7) tilted by known angles from z, on top of a
    # creep that the straight-line fit removes; plus a straight line and a circle
    t = np.arange(0.0, 14.0, 0.02)
    tilts = np.radians([0.0, 30.0, 60.0, 90.0])
    d = np.zeros((len(t), len(tilts) + 2, 3))
    ph = 2 * math.pi * t / 0.7
    for g, a in enumerate(tilts):
        major = np.array([math.sin(a), 0.0, math.cos(a)])
        minor = np.array([math.cos(a), 0.0, -math.sin(a)])
        d[:, g] = 2e-3 * np.outer(np.cos(ph), major) + 1e-3 * np.outer(np.sin(ph), minor) + np.outer(t, [1e-3, 0, 0])
    d[:, -2] = np.outer(np.cos(ph), [0, 1e-3, 0])                       # a line along y: θ = 90°
    d[:, -1] = 1e-3 * np.column_stack([np.cos(ph), np.sin(ph), 0 * ph])  # a circle in x–y
    o = orbit_axes(d, t)
    assert o["theta_deg"][:4].to_numpy() == pytest.approx(np.degrees(tilts), abs=0.5)
    assert o["x_theta_deg"][:4].to_numpy() == pytest.approx(90 - np.degrees(tilts), abs=0.5)  # in the x–z plane
    assert o["normal_theta_deg"][:4].to_numpy() == pytest.approx(90.0, abs=0.5)             # normal along y
    assert o["normal_theta_deg"][5] == pytest.approx(0.0, abs=0.5)                          # x–y circle
    assert o["amplitude"][:4].to_numpy() == pytest.approx(2e-3 / math.sqrt(2), rel=0.02)
    assert o["flatness"][:4].to_numpy() == pytest.approx(0.5, abs=0.02)
    assert o["planarity"].to_numpy().max() < 1e-6
    assert o["flatness"][4] < 1e-6 and o["theta_deg"][4] == pytest.approx(90.0)
    assert o["flatness"][5] == pytest.approx(1.0, abs=0.02)
    # isotropic axes follow sin θ on [0, 90°] within their noise
    rng = np.random.default_rng(3)
    axes = rng.normal(size=(20000, 3))
    theta = np.degrees(np.arccos(np.abs(axes[:, 2]) / np.linalg.norm(axes, axis=1)))
    h = axis_histogram(theta, bins=9)
    expected = len(theta) * h["isotropic"].to_numpy() * (math.pi / 2) / 9
    assert expected.sum() == pytest.approx(len(theta))
    assert float((((h["count"].to_numpy() - expected) ** 2) / expected).sum()) < 27.9  # χ² 8 dof, p = 1e-3
    with pytest.raises(gf.InvalidParameterError, match="disp"):
        orbit_axes(np.zeros((2, 3, 3)), np.arange(2.0))


def test_held_grains_on_a_contact_graph_with_removal_rounds():
    # grains 0..5, plate spheres 6, 7, 8; all overlaps 0.01 except one touch of 1e-5
    pairs = [(0, 6), (0, 7), (0, 8),            # 0: three plate contacts -> held
             (1, 0), (1, 6), (1, 2),            # 1: held only while 2 is
             (2, 3),                            # 2: two contacts -> not held
             (3, 7), (3, 8),                    # 3: held only while 2 is
             (4, 0), (4, 6), (4, 7),            # 4: one of its three contacts bears no load
             (5, 0), (5, 6), (5, 7), (5, 8)]    # 5: held
    i, j = np.array(pairs).T
    ov = np.full(len(pairs), 0.01)
    ov[pairs.index((4, 0))] = 1e-5
    c = {"i": i, "j": j, "overlap": ov}
    assert R.held(c, 6).tolist() == [True, False, False, False, False, True]
    assert R.held(c, 6, force_fraction=0.0).tolist() == [True, False, False, False, True, True]
    assert R.contact_counts(c, 6).tolist() == [6, 3, 2, 3, 3, 4]
    persist = R.rattlers_by_holding([[True] * 6, [True] * 5 + [False], [False] * 5 + [True]])
    assert persist.tolist() == [False] * 6  # held at 2 of 3 snapshots
    for kw, name in ((dict(min_contacts=0), "min_contacts"), (dict(force_fraction=1.0), "force_fraction")):
        with pytest.raises(gf.InvalidParameterError, match=name):
            R.held(c, 6, **kw)
    with pytest.raises(gf.InvalidParameterError, match="min_held_fraction"):
        R.rattlers_by_holding(np.ones((2, 6), bool), min_held_fraction=2.0)


def test_rattlers_of_a_packing_with_loose_grains_in_cages():
    # a compressed simple-cubic packing (spacing 0.99, overlap 0.01) between two fixed plates;
    # two sites hold a small grain (r = 0.4: loose in its cage) and one a grain that barely
    # touches its six neighbours (overlap 2e-4, 2 % of the others' force)
    s, n = 0.99, 4
    g = (np.arange(n) + 0.5) * s
    xy = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    grains = np.concatenate([np.c_[xy, np.full(len(xy), s * (k + 1))] for k in range(n)])
    loose, weak = [21, 42], 38  # interior sites (layers 1 and 2)
    radius = np.full(len(grains), 0.5)
    radius[loose] = 0.4
    radius[weak] = 0.4902
    plates = [gf.Body(np.c_[xy, np.full(len(xy), z)]) for z in (0.0, s * (n + 1))]
    sim = gf.System(grains, lx=n * s, ly=n * s, radius=radius, bodies=plates, dt=1e-3)
    snaps = []
    for _ in range(3):
        sim.steps(2)
        c = sim.contacts()
        snaps.append((R.held(c, sim.n_particles), R.contact_counts(c, sim.n_particles)))
    new = R.rattlers_by_holding([h for h, _ in snaps])
    old = R.rattlers_by_contacts(np.mean([k for _, k in snaps], axis=0))
    assert np.flatnonzero(new).tolist() == sorted(loose + [weak])
    assert np.flatnonzero(old).tolist() == loose  # the weak grain has six touching contacts


def test_sampled_record_of_a_fault_and_its_tables():
    f = gf.Fault(**TINY_FAULT)
    f.run(until=5.0)
    # 25 time units: the trajectories keep the central 9 (8 dropped at each end)
    rec = E.sample_velocities(f, window=25.0, sample_every=20, snapshot_every=10, positions=True)
    assert rec.v.shape == (251, f.n_particles, 3) and rec.t[0] == f.time
    assert rec.held.shape == (26, f.n_particles) and rec.positions.shape == rec.v.shape
    assert f.time == pytest.approx(5.0, abs=f.dt)  # the source did not move
    tabs = E.analyse(rec, lead=10.0, omegas=np.linspace(0.1, 20, 50))
    corr = tabs["correlation"]
    keys = set(corr.select("component", "reference").unique().iter_rows())
    assert keys == {(c, r) for c in E.GRAIN_COMPONENTS for r in ("raw", "global", "layer")} | \
        {(c, "raw") for c in E.COLLECTIVE_COMPONENTS}
    for comp in E.GRAIN_COMPONENTS:
        for ref in ("raw", "layer"):
            assert corr.filter((corr["component"] == comp) & (corr["reference"] == ref))["C"][0] == pytest.approx(1.0)
    frac = tabs["angle_fractions"]
    assert frac.height == 6 and frac["near_90"].is_between(0, 1).all()
    assert (frac["below_45"] <= frac["within_45_of_z"]).all()
    rat = tabs["rattlers"].row(0, named=True)
    assert 0 <= rat["fraction_held"] <= 1 and 0 <= rat["fraction_contacts"] <= 1
    ang = tabs["angles"]
    assert set(ang["grains"].unique()) == {"all", "backbone"}
    assert set(ang["reference"].unique()) == {"raw", "global", "layer"}
    backbone = ~R.rattlers_by_holding(rec.held)
    grains = choose_grains(rec.positions[0], backbone, lx=5.0, ly=5.0)
    assert all(backbone[grains[:4]]) and len(set(grains)) == len(grains)
    traj = trajectories(rec, grains, lead=10.0, backbone=backbone)
    central = (rec.t >= rec.t[0] + EDGE) & (rec.t <= rec.t[-1] - EDGE)
    assert traj.height == len(grains) * central.sum() and traj["t_rel"].min() == pytest.approx(EDGE, abs=0.1)
    orb = orbits(rec, lead=10.0, backbone=backbone)
    assert orb.height == f.n_particles and set(orb["role"].unique()) <= {"backbone", "rattler"}
    assert orb["theta_deg"].is_between(0.0, 90.0).all()
    pert = E.sample_velocities(f, window=0.5, perturbation=gf.replicas.periodic("P+", alpha=0.05, omega=4.0))
    assert pert.perturbation == "P+" and not np.array_equal(pert.plate_v, rec.plate_v[: len(pert.t)])
    # the driven run (V kept) is another replica: the spring's end moves, the plate feels it
    drv = E.sample_velocities(f, window=0.5, keep_drive=True)
    assert drv.v.shape == pert.v.shape and not np.array_equal(drv.plate_v, rec.plate_v[: len(drv.t)])
    assert f.time == pytest.approx(5.0, abs=f.dt)


def test_bad_inputs_name_the_parameter():
    f = gf.Fault(**TINY_FAULT)
    for kw, name in ((dict(window=0.0), "window"), (dict(sample_every=0), "sample_every"),
                     (dict(snapshot_every=1.5), "snapshot_every")):
        with pytest.raises(gf.InvalidParameterError, match=name):
            E.sample_velocities(f, **kw)
    rec = E.sample_velocities(f, window=0.1)
    with pytest.raises(gf.InvalidParameterError, match="`rec`"):
        trajectories(rec, [0], lead=1.0, backbone=np.ones(f.n_particles, bool))
    short = E.sample_velocities(f, window=20.0, sample_every=50, positions=True)
    with pytest.raises(gf.InvalidParameterError, match=r"`window`.*at least 24"):
        trajectories(short, [0], lead=1.0, backbone=np.ones(f.n_particles, bool))
    with pytest.raises(gf.InvalidParameterError, match="backbone"):
        choose_grains(np.zeros((5, 3)), np.zeros(5, bool), lx=5.0, ly=5.0)
    with pytest.raises(gf.InvalidParameterError, match="`h`"):
        spectrum(np.ones(5), 0.0)


def _standing_wave_record(omega, *, layers=10, per_layer=40, n=2001, h=0.02, amp=1e-3, noise=1e-4, seed=4):
    """A VelocityRecord whose grains move with a vertical standing wave at ``omega`` uniform in
    each layer (v_z = amp·sin(π z / W)·cos(ω t), the shape of Eq. 4.1's mode) plus white noise."""
    rng = np.random.default_rng(seed)
    z = np.repeat(np.arange(layers) + 0.5, per_layer)
    t = np.arange(n) * h
    v = noise * rng.normal(size=(n, len(z), 3))
    v[:, :, 2] += amp * np.sin(math.pi * z / layers)[None, :] * np.cos(omega * t)[:, None]
    k = np.arange(0, n, 25)
    return E.VelocityRecord(t0=0.0, t=t, v=v, z0=z, plate_v=np.zeros((n, 3)), snapshots=k,
                            held=np.ones((len(k), len(z)), bool), contacts=np.full((len(k), len(z)), 6))


def test_raw_correlation_shows_a_layer_uniform_standing_wave_and_the_layer_option_removes_it():
    """The review's raw C has a line at the wave's ω in Ĉ; the layer-relative option removes any
    motion uniform within a layer, so this wave, by construction (what the option does)."""
    omega = 1.25 * math.pi
    rec = _standing_wave_record(omega)
    om = np.linspace(0.3 * math.pi, 4 * math.pi, 371)
    tabs = E.analyse(rec, lead=10.0, omegas=om)
    spec = tabs["spectrum"]

    def line(comp, ref):
        d = spec.filter((spec["component"] == comp) & (spec["reference"] == ref))
        return d["omega"].to_numpy(), d["C_hat"].to_numpy()

    for comp in ("xyz", "z", "layer_mean_z"):
        o, a = line(comp, "raw")
        assert spectral_peak(o, a, band=(0.5 * math.pi, 3 * math.pi)) == pytest.approx(omega, rel=0.02)
        assert a.max() > 0.3  # a cosine gives 1/2; the noise takes a little
    o, a = line("xyz", "layer")
    assert a.max() < 0.05 * line("xyz", "raw")[1].max()      # the wave is gone: noise only
    # the global-mean reference keeps it only partly: the mode has a non-zero mean over the gouge
    assert line("xyz", "global")[1].max() > 0.1


def test_high_pass_removes_creep_and_keeps_the_oscillation_and_its_frequency():
    from granfault.endogenous.trajectories import HIGH_PASS, dominant_frequency, high_pass

    t = np.arange(2001) * 0.02
    osc = 1e-5 * np.sin(1.25 * math.pi * t)
    creep = 1e-3 * np.expm1(t / 20) / np.expm1(2.0)       # accelerating, 100× the oscillation
    x = np.column_stack([osc + creep, creep])
    hp = high_pass(x, t)
    assert np.abs(hp[200:-200, 0] - osc[200:-200]).max() < 0.15 * 1e-5   # away from the record's ends
    assert np.abs(hp[:, 1]).max() < 0.1 * np.abs(creep).max() and HIGH_PASS == pytest.approx(0.25 * math.pi)
    assert dominant_frequency(hp, t)[0] == pytest.approx(1.25 * math.pi, abs=2 * math.pi / 40)


def test_endogenous_run_before_and_after_slips_then_pool(tmp_path):
    """`endogenous run` on two slips of a slippy tiny fault (before and after each), then `pool`:
    the tables carry phase and offset, and every pooled mean is the mean over the two slips."""
    import polars as pl
    from conftest import cli, preset_as
    from test_replicas import SLIPPY

    with preset_as("slippy", {k: v for k, v in SLIPPY.items() if k != "seed"}, until=100.0):
        assert cli("run", "fault", "--preset", "slippy", "--seed", SLIPPY["seed"], "--out", tmp_path / "run",
                   "--quiet", "--threads", 1) == 0
    slips = pl.read_parquet(tmp_path / "run" / "slips.parquet")
    done = [i for i, r in enumerate(slips.iter_rows(named=True)) if r["complete"] and r["t_start"] > 8]
    assert len(done) >= 2
    outs = []
    for k in done[:2]:
        outs.append(tmp_path / f"slip{k}")
        assert cli("endogenous", "run", tmp_path / "run", "--slip", k, "--leads", "2,4", "--after", "1",
                   "--perturbed-leads", "2", "--trajectory-leads", "", "--window", "2", "--out", outs[-1]) == 0
    spec = pl.read_parquet(outs[0] / "spectrum.parquet")
    assert set(spec.select("phase", "offset").unique().iter_rows()) == {("before", 2.0), ("before", 4.0),
                                                                         ("after", 1.0)}
    te = float(slips["t_end"][done[0]])
    after = spec.filter(pl.col("phase") == "after")
    assert after["t"][0] == pytest.approx(te + 1.0, abs=0.01) and after["lead"][0] < 0
    assert cli("endogenous", "pool", *outs, "--omega-af", 4.0, "--out", tmp_path / "pool") == 0
    pooled = pl.read_csv(tmp_path / "pool" / "chat_pooled.csv")
    per = pl.read_csv(tmp_path / "pool" / "chat_per_slip.csv")
    sel = dict(component="xyz", reference="raw", phase="before", offset=2.0, label="ω_AF measured")
    row = pooled.filter(**sel)
    assert row["n_slips"][0] == 2 and row["C_hat_mean"][0] == pytest.approx(per.filter(**sel)["C_hat"].mean())
    fr = pl.read_csv(tmp_path / "pool" / "angle_fractions_pooled.csv")
    assert set(fr["perturbation"].unique()) == {"none", "P+"}
    assert pl.read_csv(tmp_path / "pool" / "rattlers_per_slip.csv").height == 2
    assert (tmp_path / "pool" / "chat_pooled.png").is_file() and (tmp_path / "pool" / "lines_pooled.csv").is_file()
    import json
    info = json.loads((tmp_path / "pool" / "pool.json").read_text())  # what the CSVs were pooled from
    assert len(info["sources"]) == 2 and all(m["params"]["seed"] == SLIPPY["seed"] for m in info["sources"].values())
    # the same slip twice is refused
    assert cli("endogenous", "pool", outs[0], outs[0], "--omega-af", 4.0, "--out", tmp_path / "p2") == 2


def test_band_rms_of_two_tones_separates_them():
    from granfault.endogenous.trajectories import AF_BAND, band_rms

    t = np.arange(2001) * 0.02
    x = np.column_stack([3e-5 * np.sin(1.25 * math.pi * t), 3e-5 * np.sin(0.6 * math.pi * t)])
    rms = band_rms(x, t, AF_BAND)
    assert rms[0] == pytest.approx(3e-5 / math.sqrt(2), rel=0.02) and rms[1] < 0.02 * rms[0]


def test_pooled_orbits_are_medians_per_slip_then_means_over_slips():
    import polars as pl

    from granfault.endogenous.pool import mean_se, pooled_orbits

    rows = []
    for source, fx in (("a", 0.2), ("b", 0.4)):
        for g in range(5):  # 5 backbone grains, all with the slip's values; one rattler to be ignored
            rows.append({"source": source, "lead": 20.0, "role": "backbone", "flatness": fx, "planarity": 0.1,
                         "amplitude": 1e-5, "x_theta_deg": 10.0 if g < 4 else 60.0, "theta_deg": 80.0,
                         "normal_theta_deg": 50.0, "omega_x": 4.0 if g < 2 else 2.0, "omega_z": 3.0,
                         "af_x": 2e-6, "af_z": 1e-6})
        rows.append({**rows[-1], "role": "rattler", "flatness": 0.99})
    per, over = pooled_orbits(pl.DataFrame(rows), omega_af=3.96)
    assert per["flatness"].to_list() == [0.2, 0.4] and per["major_within_30_of_x"].to_list() == [0.8, 0.8]
    assert per["omega_x_near_af"].to_list() == [0.4, 0.4] and per["af_z_over_x"].to_list() == [0.5, 0.5]
    r = over.row(0, named=True)
    assert r["flatness_mean"] == pytest.approx(0.3) and r["n_slips"] == 2
    assert r["flatness_se"] == pytest.approx(np.std([0.2, 0.4], ddof=1) / math.sqrt(2))
    one = mean_se(pl.DataFrame({"k": ["x"], "v": [1.0]}), ["k"], ["v"])
    assert one["v_se"][0] is None and one["n_slips"][0] == 1  # one slip: no error, not a zero error
