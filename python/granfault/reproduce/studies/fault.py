"""The granular fault under a spring drive (review §2a–b): claims F1–F5.

Tasks. Every level runs the quick preset (the review's fault: 10 × 10, W = 10, e = 0.8,
μ = 0.2, P0 = 1, k_n = 2000, k_d = 1, V = 0.01, dt = 5·10⁻³, the spring pre-stretched to
0.9 × the friction threshold) for seeds 1 and 2; these runs are also the ones the response and
endogenous studies branch from (:func:`base_runs`). The standard level adds one run per varied
set of docs/results/statistics.md (k_d × 0.3 and × 3, μ = 0 with a second seed and with dt / 2,
W = 5, k_n × 4, and two larger boxes with k_d scaled to keep Lx·Ly/k_d); full doubles the seeds.

=========  =====================  ==============================================
level      base runs (seeds 1–2)  varied sets
=========  =====================  ==============================================
quick      t = 4 000 each         none (F3–F5 are undecided)
standard   t = 10⁵ each           one run each, the lengths of statistics.md
full       t = 2·10⁵ each, 4 seeds  two seeds each, twice the lengths
=========  =====================  ==============================================
"""

from __future__ import annotations

from granfault.reproduce.plan import Number, Study, Task, Verdict
from granfault.reproduce.tasks import fault_task

__all__ = ["STUDY", "VARIANTS", "base_runs"]

#: End time of the base runs per level, and their seeds.
BASE = {"quick": (4000.0, (1, 2)), "standard": (1e5, (1, 2)), "full": (2e5, (1, 2, 3, 4))}

#: The varied sets of the standard level: name -> (overrides, seed, end time). The μ = 0 set
#: has a second seed and a dt / 2 check; k_n × 4 halves dt to keep 10 steps per contact.
VARIANTS: dict[str, tuple[dict[str, object], int, float]] = {
    "kd0.3": ({"k_drive": 0.3}, 1, 4.5e4),
    "kd3": ({"k_drive": 3}, 1, 2.5e4),
    "mu0": ({"mu": 0}, 1, 3e4),
    "mu0-seed2": ({"mu": 0}, 2, 1.5e4),
    "mu0-dt-half": ({"mu": 0, "dt": 0.0025, "record_every": 40}, 1, 1.5e4),
    "w5": ({"width": 5}, 1, 2e4),
    "kn4": ({"kn": 8000, "dt": 0.0025, "record_every": 40}, 1, 2e4),
    "l14-kd2": ({"lx": 14, "ly": 14, "k_drive": 2}, 1, 3e4),
    "l20-kd4": ({"lx": 20, "ly": 20, "k_drive": 4}, 1, 1.5e4),
}


def base_runs(level: str) -> list[str]:
    """The names of the base fault runs of ``level`` (``fault/seed<k>``), which the response and
    endogenous studies list in their tasks' ``needs``."""
    return [f"fault/seed{s}" for s in BASE[level][1]]


def tasks(level: str) -> list[Task]:
    until, seeds = BASE[level]
    out = [fault_task(f"fault/seed{s}", seed=s, until=until) for s in seeds]
    if level == "standard":
        out += [fault_task(f"fault/{name}", seed=seed, until=t, overrides=o)
                for name, (o, seed, t) in VARIANTS.items()]
    elif level == "full":
        out += [fault_task(f"fault/{name}-s{k}", seed=seed + k - 1, until=2 * t, overrides=o)
                for name, (o, seed, t) in VARIANTS.items() if name not in ("mu0-seed2",) for k in (1, 2)]
    return out


# --- verdicts ------------------------------------------------------------------------------------

#: F1: a stick-slip run has at least this many complete large slips per seed and spends at least
#: this fraction of its time stuck (outside slips). "Long sticks" in the review's Fig. 7.
MIN_LARGE_PER_RUN = 2
MIN_STICK_FRACTION = 0.8
#: F1: "nearly periodic" large slips: a coefficient of variation of their intervals of at most
#: 0.2 (the period within ±20 %; Poisson recurrence has CV = 1). Decided beyond 2σ either way.
CV_PERIODIC = 0.2
#: F1: "small slips (Δx < 0.1 d)" need at least this many per seed.
MIN_SMALL = 3
SMALL_SIZE = 0.1
#: Fewer large-slip intervals than this (pooled) cannot decide F1's periodicity.
MIN_INTERVALS = 10
#: F2: fewer complete slips than this (pooled) cannot decide a size distribution.
MIN_EVENTS = 50
#: F2: the power law is fitted on the fixed range 0.1–0.5 d (so exponents of different sets
#: compare) and needs at least this many microslips there; it "is shown" only over at least a
#: decade of sizes, not ruled out by the bootstrap (p > 0.1, Clauset–Shalizi–Newman) and
#: preferred to an exponential (likelihood ratio R > 0 with p < 0.1).
FIT_RANGE = (0.1, 0.5)
MIN_FIT = 10
#: F2: the exponent's independence is decided only if the errors are at most this.
TAU_ERROR_DECIDES = 0.2
#: Bootstrap resamples of every statistic (errors and CSN p): fixed seed, so a report is exact.
N_BOOTSTRAP = 500


def _catalogue(ctx, name: str):
    from granfault.fault.stats_cli import run_catalogue

    cat, _ = run_catalogue(ctx.path(name))
    return cat


def _run_info(ctx, name: str) -> dict:
    import json

    info = json.loads((ctx.path(name) / "run.json").read_text())
    return {k: info.get(k) for k in ("params", "until", "overrides", "preparation", "instruction_set")}


def _sizes(cats):
    """The sizes (d) of the complete slips of the catalogues ``cats``, pooled."""
    import polars as pl

    return pl.concat([c.filter(pl.col("complete") & (pl.col("size") > 0)) for c in cats])["size"].to_numpy()


def _series(ctx, name: str):
    """The plate position of run ``name`` against time, at most ~20 000 rows (for the staircase)."""
    from granfault.cli import rundir

    ts = rundir.read_timeseries(ctx.path(name)).select("t", "plate_x")
    return ts.gather_every(max(1, ts.height // 20000))


def _stats(cats, s_min: float | None = FIT_RANGE[0]):
    from granfault.fault.statistics import slip_statistics

    return slip_statistics(cats, s_min=s_min, n_bootstrap=N_BOOTSTRAP, min_tail=MIN_FIT)


def _bootstrap_cv(intervals, n: int = N_BOOTSTRAP) -> tuple[float, float]:
    """CV of ``intervals`` and its bootstrap standard deviation (a lower bound: consecutive
    intervals are correlated)."""
    import numpy as np

    x = np.asarray(intervals, float)
    cv = float(np.std(x, ddof=1) / np.mean(x))
    rng = np.random.default_rng(0)
    boot = [np.std(s, ddof=1) / np.mean(s) for s in (x[rng.integers(0, len(x), len(x))] for _ in range(n))]
    return cv, float(np.std(boot, ddof=1))


def _f1(ctx, names: list[str], cats, meta: dict) -> Verdict:
    import numpy as np
    import polars as pl

    from granfault.fault.plots import plot_staircase
    from granfault.fault.slips import inter_event_times

    per_run, intervals, n_small, stick = [], [], [], []
    for name, cat in zip(names, cats):
        done = cat.filter(pl.col("complete"))
        until = float(meta["runs"][name]["until"])
        n_large = int((done["kind"] == "large").sum())
        per_run.append(n_large)
        intervals.append(inter_event_times(done, large_size=0.5))
        n_small.append(int((done["size"] < SMALL_SIZE).sum()))
        stick.append(1 - float((cat["t_end"] - cat["t_start"]).sum()) / until)
    gaps = np.concatenate(intervals)
    stick_slip = min(per_run) >= MIN_LARGE_PER_RUN and min(stick) >= MIN_STICK_FRACTION
    numbers = [Number("complete large slips per run", float(np.mean(per_run)), None, "", len(per_run)),
               Number("fraction of time stuck (outside slips), lowest run", min(stick)),
               Number(f"slips < {SMALL_SIZE} d per run", float(np.mean(n_small)), None, "", len(n_small))]
    ts = _series(ctx, names[0])
    fig = plot_staircase(ts, cats[0])
    figs = (ctx.figure(fig, "F1_staircase", ts, f"plate position against time, {names[0]}, slips marked",
                       meta),)
    rule = (f"Rule: stick-slip means ≥ {MIN_LARGE_PER_RUN} complete large slips (≥ 0.5 d) in every run and ≥ "
            f"{MIN_STICK_FRACTION:.0%} of the time outside slips; 'nearly periodic' means a CV of the intervals "
            f"between large slips ≤ {CV_PERIODIC} (decided when CV ± 2σ lies on one side, with ≥ {MIN_INTERVALS} "
            f"intervals); 'small slips' means ≥ {MIN_SMALL} slips < {SMALL_SIZE} d per run. Reproduced needs all "
            "three; stick-slip alone is partly.")
    if not stick_slip:
        return Verdict("F1", "not reproduced", f"no stick-slip: {min(per_run)} large slips in the poorest run, "
                       f"stuck {min(stick):.0%} of the time", tuple(numbers), (rule,), figs)
    if len(gaps) < MIN_INTERVALS:
        return Verdict("F1", "undecided", f"stick-slip yes ({sum(per_run)} large slips in {len(names)} runs), but "
                       f"too few large slips to decide periodicity ({len(gaps)} intervals < {MIN_INTERVALS})",
                       tuple(numbers), (rule,), figs)
    cv, cv_err = _bootstrap_cv(gaps)
    numbers += [Number("interval between large slips", float(np.mean(gaps)), float(np.std(gaps, ddof=1)),
                       "time units (± standard deviation)", len(gaps)),
                Number("CV of the intervals", cv, cv_err, "", len(gaps))]
    periodic = cv + 2 * cv_err <= CV_PERIODIC
    aperiodic = cv - 2 * cv_err > CV_PERIODIC
    small = min(n_small) >= MIN_SMALL
    words = ("nearly periodic" if periodic else "not nearly periodic" if aperiodic
             else "periodic within the scatter only")
    summary = (f"stick-slip yes; the large slips recur every {np.mean(gaps):.0f} ± {np.std(gaps, ddof=1):.0f} "
               f"time units (CV {cv:.2f} ± {cv_err:.2f} over {len(gaps)} intervals): {words}; "
               f"{int(np.mean(n_small))} slips < {SMALL_SIZE} d per run")
    verdict = "reproduced" if periodic and small else "partly"
    return Verdict("F1", verdict, summary, tuple(numbers), (rule,), figs)


def _fit_numbers(stats) -> tuple[float | None, float | None, int]:
    fit = stats.sizes.fit
    return (None, None, 0) if fit is None or fit.n_tail < MIN_FIT else (fit.tau, fit.tau_err, fit.n_tail)


def _micro_fit(cats) -> tuple[float | None, float | None, int]:
    """τ ± error of the microslips of ``cats`` (pooled) on :data:`FIT_RANGE` (None with fewer than
    :data:`MIN_FIT` there): the exponent the varied sets compare, without the bootstrap."""
    import numpy as np

    from granfault.fault.gutenberg import fit_power_law

    s = _sizes(cats)
    s = s[(s >= FIT_RANGE[0]) & (s < FIT_RANGE[1])]
    if len(s) < MIN_FIT:
        return None, None, len(s)
    fit = fit_power_law(np.sort(s), s_min=FIT_RANGE[0], s_max=FIT_RANGE[1])
    return fit.tau, fit.tau_err, fit.n_tail


def _power_law_shown(stats, micro_sizes) -> tuple[bool, str]:
    """Whether the microslips show a power law by the rule of F2, and why (one clause)."""
    import numpy as np

    s = np.asarray(micro_sizes, float)
    fit, gof, ex = stats.sizes.fit, stats.sizes.goodness, stats.sizes.vs_exponential
    if fit is None:
        return False, f"no fit ({stats.sizes.note or 'too few microslips'})"
    decades = float(np.log10(s.max() / s.min())) if len(s) > 1 else 0.0
    p = gof.p_value if gof is not None else float("nan")
    clauses = [f"τ = {fit.tau:.2f} ± {fit.tau_err:.2f} on {fit.s_min:.2g}–{fit.s_max:.2g} d ({fit.n_tail} slips)",
               f"microslips over {decades:.2f} decades", f"CSN p = {p:.2f}"]
    if ex is not None:
        clauses.append(f"R vs exponential {ex.R:+.2f} (p = {ex.p:.2f})")
    shown = decades >= 1 and p > 0.1 and ex is not None and ex.R > 0 and ex.p < 0.1
    return shown, "; ".join(clauses)


def _f2(ctx, cats, variants: dict, meta: dict) -> Verdict:
    import numpy as np
    import polars as pl

    from granfault.fault.plots import plot_slip_statistics

    stats = _stats(cats)
    sizes = _sizes(cats)
    micro = sizes[sizes < 0.5]
    b = stats.bump
    tau, tau_err, n_fit = _fit_numbers(stats)
    numbers = [Number("complete slips: micro", float(len(micro)), None, "", len(sizes)),
               Number("bump position (median large size)", b.position, b.position_err, "d", b.n_large),
               Number("large slips / events", b.event_fraction, b.event_fraction_err, "", b.n_events)]
    if tau is not None:
        numbers.append(Number(f"τ on {FIT_RANGE[0]}–{FIT_RANGE[1]} d", tau, tau_err, "", n_fit))
    figs = (ctx.figure(plot_slip_statistics(stats), "F2_statistics",
                       pl.DataFrame({"size": sizes}), "sizes, inter-event times and stress drops of the base runs "
                       "pooled, with the microslip fit and the bump", meta),)
    rule = (f"Rule: the bump is shown with ≥ 10 large slips; the power law is shown when the microslips span ≥ 1 "
            f"decade, the bootstrap does not rule it out (p > 0.1) and it beats an exponential (R > 0, p < 0.1); "
            f"fitted on {FIT_RANGE[0]}–{FIT_RANGE[1]} d with ≥ {MIN_FIT} slips. The exponent's independence is "
            f"judged on the varied sets (standard level) only if their errors are ≤ {TAU_ERROR_DECIDES}. "
            "Reproduced needs bump, power law and independence; one of them is partly.")
    if len(sizes) < MIN_EVENTS:
        return Verdict("F2", "undecided", f"too few slips to decide ({len(sizes)} complete < {MIN_EVENTS}; "
                       f"{b.n_large} large, {len(micro)} micro)", tuple(numbers), (rule,), figs)
    shown, why = _power_law_shown(stats, micro)
    bump = b.n_large >= 10
    taus: dict[str, tuple[float, float]] = {}
    for name, vcats in variants.items():
        t, e, n = _micro_fit(vcats)
        if t is not None and e is not None:
            taus[name] = (t, e)
            numbers.append(Number(f"τ, {name}", t, e, "", n))
    decided = bool(taus) and tau_err is not None and tau_err <= TAU_ERROR_DECIDES \
        and all(e <= TAU_ERROR_DECIDES for _, e in taus.values())
    dev = ({k: (t - tau) / np.hypot(e, tau_err) for k, (t, e) in taus.items()}
           if tau is not None and tau_err is not None else {})
    independent = decided and all(abs(d) < 2 for d in dev.values())
    indep_text = ("exponent independent of the parameters" if independent else
                  "exponent moves with the parameters" if decided else
                  f"the exponent's independence not decided ({len(taus)} varied sets with a fit; errors "
                  f"{', '.join(f'{e:.2f}' for _, e in taus.values()) or '—'})")
    summary = (f"bump {'yes' if bump else 'no'}: {b.event_fraction:.0%} ± {b.event_fraction_err:.0%} of "
               f"{b.n_events} events, median {b.position:.2f} ± {b.position_err:.2f} d; power law "
               f"{'shown' if shown else 'not shown'} ({why}); {indep_text}")
    verdict = ("reproduced" if bump and shown and independent else "partly" if bump or shown else "not reproduced")
    return Verdict("F2", verdict, summary, tuple(numbers), (rule,), figs)


def _bump(cats):

    from granfault.fault.statistics import large_slip_bump

    sizes = _sizes(cats)
    return large_slip_bump(sizes, n_bootstrap=N_BOOTSTRAP)


def _no_variants(claim: str, what: str) -> Verdict:

    return Verdict(claim, "undecided", f"this level runs no varied sets ({what}): run --level standard")


def _f3(ctx, base, variants: dict, geometry: dict, meta: dict) -> Verdict:
    import math

    import matplotlib.pyplot as plt
    import numpy as np
    import polars as pl


    needed = ("kd0.3", "kd3", "l14-kd2", "l20-kd4")
    if not all(k in variants for k in needed):
        return _no_variants("F3", "k_d × 0.3, × 3 and two larger boxes")
    b0 = _bump(base)
    rows = []
    for name in ("default", *needed):
        b = b0 if name == "default" else _bump(variants[name])
        lx, kd = geometry[name]
        rows.append({"set": name, "L": lx, "k_d": kd, "area_over_kd": lx * lx / kd, "L_over_kd": lx / kd,
                     "position": b.position, "position_err": b.position_err, "n_large": b.n_large,
                     "ratio": b.position / b0.position,
                     "ratio_err": b.position / b0.position * math.hypot(b.position_err / b.position,
                                                                         b0.position_err / b0.position)})
    t = pl.DataFrame(rows)
    # the k_d exponent from the three sets at L = 10: log position against log k_d, weighted
    kd_sets = t.filter(pl.col("L") == 10)
    x, y = np.log(kd_sets["k_d"].to_numpy()), np.log(kd_sets["position"].to_numpy())
    w = (kd_sets["position"] / kd_sets["position_err"]).to_numpy() ** 2
    a, cov = np.polyfit(x, y, 1, w=np.sqrt(w), cov="unscaled")
    slope, slope_err = float(a[0]), float(math.sqrt(cov[0, 0]))
    # the collapse test at fixed Lx·Ly/k_d: ratio 1 (Lx·Ly/k_d sets it) or (L/k_d)/10 (L/k_d sets it)
    boxes = t.filter(pl.col("L") > 10)
    r, e = boxes["ratio"].to_numpy(), boxes["ratio_err"].to_numpy()
    chi_area = float(np.sum(((r - 1) / e) ** 2))
    chi_length = float(np.sum(((r - boxes["L_over_kd"].to_numpy() / 10) / e) ** 2))
    p_area, p_length = (math.exp(-c / 2) for c in (chi_area, chi_length))  # χ² survival, 2 dof
    numbers = [Number("bump position ∝ k_d^a: a", slope, slope_err, "", len(kd_sets)),
               *[Number(f"bump ratio to default, {row['set']}", row["ratio"], row["ratio_err"], "", row["n_large"])
                 for row in boxes.iter_rows(named=True)],
               Number("collapse on Lx·Ly/k_d: p (χ², 2 dof)", p_area),
               Number("collapse on L/k_d: p (χ², 2 dof)", p_length)]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.8))
    ax1.errorbar(kd_sets["k_d"], kd_sets["position"], kd_sets["position_err"], fmt="o")
    ax1.set(xscale="log", yscale="log", xlabel="k_d", ylabel="bump position [d]", title=f"a = {slope:.2f}")
    ax2.errorbar(t["L"], t["ratio"], t["ratio_err"], fmt="o", label="measured")
    ax2.plot(boxes["L"], boxes["L_over_kd"] / 10, "s", mfc="none", label="∝ L/k_d")
    ax2.axhline(1, color="k", lw=0.8, label="∝ Lx·Ly/k_d")
    ax2.set(xlabel="L at Lx·Ly/k_d = 100", ylabel="bump / default")
    ax2.legend()
    figs = (ctx.figure(fig, "F3_bump", t, "bump position against k_d, and the collapse test of the larger boxes",
                       meta),)
    follows = slope + 2 * slope_err < 0
    collapses = max(p_area, p_length) > 0.05
    rule = ("Rule: the bump follows k_d if its log-log slope against k_d (three sets at L = 10) is negative by > 2σ; "
            "it is set by k_d relative to the system size if the larger boxes at fixed Lx·Ly/k_d collapse on one of "
            "the review's two readings (Lx·Ly/k_d: ratio 1; L/k_d: ratio (L/k_d)/10) with χ² p > 0.05. Both: "
            "reproduced; the k_d dependence alone: partly.")
    summary = (f"the bump {'follows' if follows else 'does not follow'} k_d (∝ k_d^a, a = {slope:.2f} ± "
               f"{slope_err:.2f}); at fixed Lx·Ly/k_d the larger boxes give "
               f"{', '.join(f'{x:.2f} ± {y:.2f}' for x, y in zip(r, e))} × "
               f"the default: Lx·Ly/k_d p = {p_area:.3f}, L/k_d p = {p_length:.3f}")
    verdict = "reproduced" if follows and collapses else "partly" if follows or collapses else "not reproduced"
    return Verdict("F3", verdict, summary, tuple(numbers), (rule,), figs)


def _fraction_bar(ctx, name: str, groups: dict, caption: str, meta: dict):
    """A figure of the large-slip event fraction and the bump position per group of catalogues."""
    import matplotlib.pyplot as plt
    import polars as pl

    rows = []
    for label, cats in groups.items():
        b = _bump(cats)
        rows.append({"set": label, "n_events": b.n_events, "n_large": b.n_large, "large_fraction": b.event_fraction,
                     "large_fraction_err": b.event_fraction_err, "position": b.position,
                     "position_err": b.position_err})
    t = pl.DataFrame(rows)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.6))
    x = range(t.height)
    ax1.errorbar(x, t["large_fraction"], t["large_fraction_err"], fmt="o")
    ax1.set(ylabel="large slips / events", ylim=(0, 1.05))
    ax2.errorbar(x, t["position"], t["position_err"], fmt="o")
    ax2.set(ylabel="bump position [d]")
    for ax in (ax1, ax2):
        ax.set_xticks(list(x), t["set"].to_list(), rotation=30)
    return ctx.figure(fig, name, t, caption, meta), {r["set"]: r for r in rows}


def _sigma(a: dict, b: dict, key: str) -> float:
    import math

    return (a[key] - b[key]) / math.hypot(a[f"{key}_err"], b[f"{key}_err"])


def _f4(ctx, base, variants: dict, meta: dict) -> Verdict:

    if not all(k in variants for k in ("kd3", "w5")):
        return _no_variants("F4", "k_d × 3 and W = 5")
    fig, r = _fraction_bar(ctx, "F4_large_fraction", {"default": base, "k_d × 3": variants["kd3"],
                                                      "W = 5": variants["w5"]},
                           "large-slip fraction of events and bump position: default, stiffer drive, thinner gouge",
                           meta)
    d, kd3, w5 = r["default"], r["k_d × 3"], r["W = 5"]
    s_kd3, s_w5 = _sigma(kd3, d, "large_fraction"), _sigma(w5, d, "large_fraction")
    numbers = tuple(Number(f"large slips / events, {k}", v["large_fraction"], v["large_fraction_err"], "",
                           v["n_events"]) for k, v in r.items())
    rule = ("Rule: large slips 'tend to disappear' for a stiff drive if their share of events at k_d × 3 is below "
            "half the default's by > 2σ, and become 'less probable' with less gouge if the share at W = 5 is below "
            "the default's by > 2σ. Each part that holds counts; the case without gouge is not run, so the best "
            "verdict is partly.")
    disappear = kd3["large_fraction"] + 2 * kd3["large_fraction_err"] < 0.5 * d["large_fraction"]
    thinner = s_w5 < -2
    summary = (f"k_d × 3: large slips {kd3['large_fraction']:.0%} ± {kd3['large_fraction_err']:.0%} of events "
               f"({s_kd3:+.1f} σ from the default's {d['large_fraction']:.0%}; bump "
               f"{kd3['position']:.2f} ± {kd3['position_err']:.2f} d); W = 5: {w5['large_fraction']:.0%} ± "
               f"{w5['large_fraction_err']:.0%} ({s_w5:+.1f} σ); no gouge not attempted")
    return Verdict("F4", "partly" if disappear or thinner else "not reproduced", summary, numbers, (rule,), (fig,))


def _f5(ctx, base, variants: dict, meta: dict) -> Verdict:

    if "mu0" not in variants:
        return _no_variants("F5", "μ = 0")
    groups = {"μ = 0.2": base, **{k: variants[k] for k in ("mu0", "mu0-seed2", "mu0-dt-half") if k in variants}}
    fig, r = _fraction_bar(ctx, "F5_friction", groups, "large-slip fraction and bump position, μ = 0.2 against "
                                                       "μ = 0 (a second seed and dt / 2 as checks)", meta)
    d, m = r["μ = 0.2"], r["mu0"]
    s_pos, s_frac = _sigma(m, d, "position"), _sigma(m, d, "large_fraction")
    numbers = tuple(Number(f"{q}, {k}", v[key], v[f"{key}_err"], unit, v["n_events"]) for k, v in r.items()
                    for q, key, unit in (("bump position", "position", "d"), ("large slips / events",
                                                                               "large_fraction", "")))
    rule = ("Rule: the statistics are 'the same' if the μ = 0 run's bump position and large-slip share both lie "
            "within 2σ of the default's (reproduced); a difference beyond 3σ in either is not reproduced; between: "
            "partly. The second μ = 0 seed and the dt / 2 run are checks shown beside it.")
    worst = max(abs(s_pos), abs(s_frac))
    verdict = "reproduced" if worst < 2 else "not reproduced" if worst > 3 else "partly"
    summary = (f"μ = 0 moves the bump to {m['position'] / d['position']:.2f} × the default ({s_pos:+.1f} σ) and the "
               f"large slips to {m['large_fraction']:.0%} ± {m['large_fraction_err']:.0%} of events "
               f"({d['large_fraction']:.0%} at μ = 0.2, {s_frac:+.1f} σ)")
    return Verdict("F5", verdict, summary, numbers, (rule,), (fig,))


def verdicts(ctx) -> list:
    """F1–F5 from the base runs (pooled) and, where the level has them, the varied sets."""
    base_names = base_runs(ctx.level)
    base = [_catalogue(ctx, n) for n in base_names]
    variants: dict[str, list] = {}
    geometry = {"default": (10.0, 1.0)}
    for t in tasks(ctx.level):
        key = t.name.split("/", 1)[1]
        if key.startswith("seed"):
            continue
        group = key.rsplit("-s", 1)[0] if ctx.level == "full" else key
        variants.setdefault(group, []).append(_catalogue(ctx, t.name))
        o = t.params["overrides"]
        geometry[group] = (float(o.get("lx", 10)), float(o.get("k_drive", 1)))
    meta = {"runs": {t.name: _run_info(ctx, t.name) for t in tasks(ctx.level)}}  # beside every figure table
    measured = {k: v for k, v in variants.items() if k in VARIANTS}
    return [_f1(ctx, base_names, base, meta), _f2(ctx, base, measured, meta),
            _f3(ctx, base, variants, geometry, meta), _f4(ctx, base, variants, meta), _f5(ctx, base, variants, meta)]


STUDY = Study("fault", "The granular fault: stick-slip and slip statistics (§2a–b)",
              ("F1", "F2", "F3", "F4", "F5"), tasks, verdicts)
