"""Vibrated media (review §3b–c): the vibrated fault, the vane and the cross probe in the shaken
bed; claims V1–V5.

Tasks. Every task is one ``granfault bed scan`` or ``granfault vibrated-fault scan`` of
docs/results/vibration.md, split per curve (amplitude × restitution pair, or bath η × seed) so
that two workers stay busy and a kill loses one curve. A curve's points are clones of one bed
prepared per (e_g, e_b, seed), so a split scan gives the whole scan's v bit for bit (v/v_max to round-off).

=========  ===============================================  =========================================
level      shaken bed (cross probe, vane)                   vibrated fault (5 × 5, W = 3, A = 0.1)
=========  ===============================================  =========================================
quick      ``--preset quick`` re-sized: 12 f/f1 from 0.5    ``--preset quick`` (10 + 40 time units),
           to 56, A = 0.025 and 0.05, e_g = e_b = 0.5–0.9,  13 f from 0.1 to 32, η = 0, 1, 3, seeds 3, 4
           2 seeds, 15 + 60 time units; the vane at 8 f/f1
           up to 28, both A, 2 seeds
standard   the page: ``review`` (8 curves × 3 seeds),        ``--preset demo`` (21 f, 50 + 300),
           ``mixed`` (4), ``vane`` (2 A), ``stiffness`` at   η = 0, 1, 3, seeds 3 and 4
           k_n = 2e4, 2e5 (3 e each, 2 seeds) and 2e6
           (1 seed, 100-unit window), the force scans
           F = 10, 20, 35
full       standard with twice the seeds                   standard with seeds 3–6
=========  ===============================================  =========================================

Verdicts (each rule is stated in its Verdict's details, thresholds are named below):

* V1 (Eq. 3.9): per η, the first f where μ lies significantly below the unvibrated μ against
  Eq. 3.9's f1 (agreement: f1 within one grid step of that point).
* V2 (Eq. 3.10): at η = 0, the minimum of μ(f) and the midpoint of its recovery against
  Eq. 3.10's f2 in both readings (literal and angular).
* V3 (Fig. 5): the vane's ω: slow at the lowest f, fast at the peak, slow again at the highest f.
* V4 (Fig. 6, Eq. 3.11): the measured f1 (v/v_max rising through 0.2) over Eq. 3.11 for every
  curve at k_n = 2000: collapse, offset and e-dependence.
* V5 (Fig. 6 inset): the zero-intercept law f2/f1 = b/(1 − e²) fitted per (k_n, A).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl

from granfault.reproduce.plan import Context, Number, Study, Task, Verdict

__all__ = ["STUDY", "tasks", "verdicts"]

CLAIMS = ("V1", "V2", "V3", "V4", "V5")

#: Significance of a difference between two means, in combined standard errors (a choice: 3σ, so
#: that a difference within the scatter never counts).
K_SIGMA = 3.0
#: V3: the vane's peak ω must exceed its ω at the lowest and at the highest f by this factor
#: (a choice: the page's curves rise 30–45× and fall 40–250×; a factor 5 marks a fluidised regime,
#: not a plateau with noise).
FAST_FACTOR = 5.0
#: V4: the band about Eq. 3.11 within which every f1_measured/f1_Eq.3.11 must lie (beyond its
#: errors) for the curves to collapse at Eq. 3.11 (a choice: 1.5 steps of the 20 % f/f1 grid about
#: f1, and below sqrt(2), the factor between the two amplitudes' ratios if f1 did not depend on A).
COLLAPSE_BAND = 1.3
#: V1: smallest relative drop of μ below the unvibrated μ that counts as the friction dropping
#: (a choice: the page's η = 0 fault falls by 6 % at f = 0.15 and by 21 % at 0.2, where it reads
#: the onset; a few-% dip of a short window is not "friction drops").
DROP_MIN = 0.1
#: V2: the recovery midpoint counts as at Eq. 3.10's f2 within this factor (a choice: one step of
#: the demo grid at high f, 11 → 16 → 22).
MIDPOINT_FACTOR = 1.5
#: V5: largest χ²/dof at which the zero-intercept law f2/f1 = b/(1 − e²) is accepted (a choice:
#: p ≈ 0.005–0.02 for the 2–3 degrees of freedom of 3–4 restitutions).
CHI2_DOF_MAX = 4.0
#: V5: fewest restitutions e_g = e_b of one (k_n, A) for a fit with χ² (two parameters + 1 dof).
MIN_RESTITUTIONS = 3

# --- the protocol of each level ---------------------------------------------------------------------
_SAME_E = (0.5, 0.7, 0.8, 0.9)
_QUICK_RATIOS = "0.5,0.7,0.85,1,1.2,1.5,2,4,7.5,14,28,56"
_QUICK_VANE_RATIOS = "0.5,0.85,1.2,2,4,7.5,14,28"
_QUICK_FAULT_FREQS = "0.1,0.15,0.2,0.25,0.3,0.4,0.6,1,2,4,8,16,32"
_QUICK_WINDOW = ["--window", "60", "--transient", "15", "--seeds", "2"]
_DAMPINGS = (0.0, 1.0, 3.0)
#: docs/results/vibration.md: wall seconds of each scan on one worker and its points.
_PAGE_COST = {"review": (783, 8), "mixed": (708, 4), "vane": (104, 2), "2e4": (771, 3), "2e5": (1706, 3),
              "2e6": (434, 2)}
_STIFF_2E6 = ["--seeds", "1", "--window", "100", "--transient", "20", "--ratios",
              "0.5,0.7,0.85,1,1.2,1.5,2,3,4,5.5,7.5,10,14,20,28,40,56,80,113,160,226,320"]
_FORCE_RATIOS = "0.5,0.6,0.7,0.77,0.85,0.92,1,1.1,1.2,1.5,2,3,5"


#: Both kinds of task are a `granfault` command (:func:`granfault.reproduce.tasks.study_command`):
#: ``bed scan`` writes scan.parquet, transitions.parquet and run.json, ``vibrated-fault scan``
#: mu_scan.parquet and run.json.
_COMMAND = "granfault.reproduce.tasks:study_command"


def _bed(name: str, args: list[str], cost: float) -> Task:
    return Task(f"vibration/{name}", _COMMAND, {"words": ["bed", "scan"], "args": args}, cost=cost)


def _fault(eta: float, seed: int, args: list[str], cost: float) -> Task:
    return Task(f"vibration/fault-eta{eta:g}-s{seed}", _COMMAND,
                {"words": ["vibrated-fault", "scan"], "args": [*args, "--seed", str(seed), "--damping", f"{eta:g}"]},
                cost=cost)


def _quick_tasks() -> list[Task]:
    out = [_bed(f"bed-quick-A{a:g}-e{e:g}-{e:g}", ["--preset", "quick", "--ratios", _QUICK_RATIOS, "--amplitudes",
                                                 f"{a:g}", "--restitution", f"{e:g}:{e:g}", *_QUICK_WINDOW],
                cost=18.0 if a < 0.05 else 10.0)
           for a in (0.025, 0.05) for e in _SAME_E]
    out += [_bed(f"vane-A{a:g}", ["--preset", "vane", "--ratios", _QUICK_VANE_RATIOS, "--amplitudes", f"{a:g}",
                                  *_QUICK_WINDOW], cost=8.0) for a in (0.025, 0.05)]
    out += [_fault(eta, seed, ["--preset", "quick", "--frequencies", _QUICK_FAULT_FREQS], cost=4.0)
            for eta in _DAMPINGS for seed in (3, 4)]
    return out


def _standard_tasks(scale: int) -> list[Task]:
    """The page's commands, one task per curve; ``scale`` multiplies the seeds (full: 2)."""
    def seeds(n: int) -> list[str]:
        return [] if scale == 1 else ["--seeds", str(n * scale)]

    def cost(key: str) -> float:
        wall, parts = _PAGE_COST[key]
        return scale * wall / parts

    out = [_bed(f"bed-review-A{a:g}-e{e:g}-{e:g}", ["--preset", "review", "--amplitudes", f"{a:g}",
                                                  "--restitution", f"{e:g}:{e:g}", *seeds(3)], cost("review"))
           for a in (0.025, 0.05) for e in _SAME_E]
    out += [_bed(f"bed-mixed-e{g:g}-{b:g}", ["--preset", "mixed", "--restitution", f"{g:g}:{b:g}", *seeds(3)],
                 cost("mixed")) for g, b in ((0.9, 0.5), (0.5, 0.9), (0.9, 0.7), (0.7, 0.9))]
    out += [_bed(f"vane-A{a:g}", ["--preset", "vane", "--amplitudes", f"{a:g}", *seeds(3)], cost("vane"))
            for a in (0.025, 0.05)]
    out += [_bed(f"bed-stiff{kn}-e{e:g}-{e:g}", ["--preset", "stiffness", "--kn", kn, "--restitution",
                                               f"{e:g}:{e:g}", *seeds(2)], cost(kn))
            for kn in ("2e4", "2e5") for e in (0.5, 0.8, 0.9)]
    stiff = _STIFF_2E6 if scale == 1 else ["--seeds", str(scale), *_STIFF_2E6[2:]]
    out += [_bed(f"bed-stiff2e6-e{e:g}-{e:g}", ["--preset", "stiffness", "--kn", "2e6", "--restitution",
                                              f"{e:g}:{e:g}", *stiff], cost("2e6")) for e in (0.5, 0.9)]
    out += [_bed(f"force-F{f}", ["--preset", "review", "--amplitudes", "0.05", "--restitution", "0.8:0.8",
                                 "--set", f"force={f}", "--ratios", _FORCE_RATIOS, *seeds(3)], 35.0 * scale)
            for f in (10, 20, 35)]
    fault_seeds = (3, 4) if scale == 1 else (3, 4, 5, 6)
    # the page's 22-32 s are on 2 worker processes
    out += [_fault(eta, s, ["--preset", "demo"], 55.0) for eta in _DAMPINGS for s in fault_seeds]
    return out


def tasks(level: str) -> list[Task]:
    """The tasks of ``level`` (see the module docstring)."""
    if level == "quick":
        return _quick_tasks()
    return _standard_tasks(1 if level == "standard" else 2)


# --- loading ----------------------------------------------------------------------------------------
def _dirs(ctx: Context, prefix: str) -> list[Path]:
    """The distinct finished directories of this study's tasks named ``vibration/<prefix>...``."""
    seen: dict[Path, None] = {}
    for name, path in sorted(ctx.outputs.items()):
        if name.startswith(f"vibration/{prefix}") and path.is_dir():
            seen.setdefault(path.resolve(), None)
    return list(seen)


def _read(dirs: Sequence[Path], file: str) -> tuple[pl.DataFrame | None, dict[str, Any]]:
    """The tables ``file`` of ``dirs`` stacked, and their run.json by directory name (metadata)."""
    from granfault.tables import read_parquet

    frames, runs = [], {}
    for d in dirs:
        df, meta = read_parquet(d / file)
        if "kn" not in df.columns:
            df = df.with_columns(pl.lit(float(meta.get("base", {}).get("kn", 2000.0))).alias("kn"))
        frames.append(df)
        run = d / "run.json"
        runs[d.name] = json.loads(run.read_text()) if run.is_file() else meta
    if not frames:
        return None, {}
    return pl.concat(frames, how="diagonal_relaxed"), runs


def _meta(runs: dict[str, Any]) -> dict[str, Any]:
    """Figure metadata: each source scan's preset, parameters and wall time (run.json)."""
    keep = ("preset", "spec", "base", "params", "amplitude", "wall_seconds", "scene", "detected")
    return {"sources": {k: {f: v.get(f) for f in keep if f in v} for k, v in runs.items()}}


# --- the vibrated fault: V1, V2 -----------------------------------------------------------------------
def fault_means(df: pl.DataFrame) -> pl.DataFrame:
    """Seed means of μ(f) per bath η: ``mu``, ``err`` (the larger of the seeds' standard error and
    the mean block error / sqrt(n)), ``n`` seeds, and Eq. 3.9–3.10's f1, f2 (angular reading)."""
    ok = df.filter(pl.col("status") == "ok")
    agg = (ok.group_by("eta", "f").agg(pl.col("mu").mean().alias("mu"), pl.col("mu").std(ddof=1).alias("sd"),
                                       pl.len().alias("n"), pl.col("mu_err").mean().alias("blk"),
                                       pl.col("f1_theory").first(), pl.col("f2_theory").first())
           .sort("eta", "f"))
    sem = (pl.col("sd") / pl.col("n").sqrt()).fill_null(0.0).fill_nan(0.0)
    return agg.with_columns(pl.max_horizontal(sem, pl.col("blk") / pl.col("n").sqrt()).alias("err")).drop("sd", "blk")


def friction_onset(f: np.ndarray, mu: np.ndarray, err: np.ndarray, mu0: float, err0: float) -> int | None:
    """Index of the first f (sorted, f > 0) where μ lies below the unvibrated μ0 by more than
    K_SIGMA combined errors and by DROP_MIN · μ0 at least (None if nowhere)."""
    for i in range(len(f)):
        if mu0 - mu[i] > max(K_SIGMA * math.hypot(err0, err[i]), DROP_MIN * mu0):
            return i
    return None


def within_step(f: np.ndarray, i: int, target: float) -> bool:
    """Whether ``target`` lies within one grid step of the grid point ``f[i]``
    (f[i−1] ≤ target ≤ f[i+1], the ends open)."""
    lo = f[i - 1] if i > 0 else 0.0
    hi = f[i + 1] if i + 1 < len(f) else math.inf
    return lo <= target <= hi


def v1_rule(agree: dict[float, bool | None]) -> str:
    """V1 from Eq. 3.9's agreement per η (None: no drop at that η): reproduced if the drop starts
    at Eq. 3.9's f1 for every η, partly if it does at η = 0 only or at some η, not reproduced if
    it does at none (or there is no drop at η = 0)."""
    if not agree or agree.get(0.0) is None:
        return "not reproduced"
    if all(agree.values()):
        return "reproduced"
    return "partly" if any(agree.values()) else "not reproduced"


def v2_rule(*, recovers: bool, minimum_at_f2: bool, midpoint_at_f2: bool) -> str:
    """V2: reproduced if μ recovers with its minimum and its recovery midpoint at Eq. 3.10's f2
    (one reading), partly if it recovers with one of them there, else not reproduced."""
    if not recovers:
        return "not reproduced"
    if minimum_at_f2 and midpoint_at_f2:
        return "reproduced"
    return "partly" if (minimum_at_f2 or midpoint_at_f2) else "not reproduced"


def _midpoints(df: pl.DataFrame) -> np.ndarray:
    """The recovery midpoint (detect_friction_drop's f2) of each seed's μ(f) at η = 0."""
    from granfault.vibration.vibrated_fault import detect_friction_drop

    out = []
    for _, g in df.filter((pl.col("status") == "ok") & (pl.col("eta") == 0)).group_by("seed", maintain_order=True):
        d = detect_friction_drop(g.get_column("f").to_numpy(), g.get_column("mu").to_numpy())
        out.append(d["f2"])
    return np.array(out, dtype=float)


def _fault_figure(ctx: Context, df: pl.DataFrame, means: pl.DataFrame, runs: dict[str, Any], claim: str,
                  caption: str):
    from granfault.figures import axes_or_new
    from granfault.vibration.plots import plot_mu_damping

    fig = plot_mu_damping(df, axes_or_new(size=(7, 5)))
    fig.tight_layout()
    return ctx.figure(fig, f"{claim.lower()}_mu_damping", means, caption, _meta(runs))


def _v1(ctx: Context, df: pl.DataFrame, means: pl.DataFrame, runs: dict[str, Any]) -> Verdict:
    numbers, lines = [], []
    agree: dict[float, bool | None] = {}
    for (eta,), g in means.group_by(["eta"], maintain_order=True):
        st, vib = g.filter(pl.col("f") == 0), g.filter(pl.col("f") > 0).sort("f")
        if st.height == 0 or vib.height < 3:
            continue
        mu0, e0 = float(st["mu"][0]), float(st["err"][0])
        f, mu, err = (vib.get_column(c).to_numpy() for c in ("f", "mu", "err"))
        f1 = float(vib["f1_theory"][0])
        i = friction_onset(f, mu, err, mu0, e0)
        n = int(vib["n"].to_numpy().min())
        numbers += [Number(f"unvibrated μ (η = {eta:g})", mu0, e0, "", n),
                    Number(f"Eq. 3.9 f1 (η = {eta:g})", f1, None, "1/time")]
        if i is None:
            agree[float(eta)] = None
            lines.append(f"η = {eta:g}: μ never falls {K_SIGMA:g}σ below the unvibrated {mu0:.3g} ± {e0:.2g}.")
            continue
        agree[float(eta)] = within_step(f, i, f1)
        numbers += [Number(f"first f with a significant drop (η = {eta:g})", float(f[i]), None, "1/time", n),
                    Number(f"μ there (η = {eta:g})", float(mu[i]), float(err[i]), "", n),
                    Number(f"minimum μ (η = {eta:g})", float(mu.min()), float(err[int(np.argmin(mu))]), "", n)]
        prev = f"{f[i - 1]:g}" if i > 0 else "—"
        lines.append(f"η = {eta:g}: μ first drops at f = {f[i]:g} ({mu[i]:.3g} ± {err[i]:.2g} against "
                     f"{mu0:.3g} ± {e0:.2g}; previous grid point {prev}); Eq. 3.9 f1 = {f1:.3g}: "
                     f"{'within' if agree[float(eta)] else 'not within'} one grid step.")
    verdict = v1_rule(agree)
    etas = ", ".join(f"{k:g}" for k, v in agree.items() if v)
    summary = (f"the drop of μ starts at Eq. 3.9's f1 at η = {etas or 'none'} of {len(agree)} baths; "
               + " ".join(lines[:1]))
    seeds = int(df.get_column("seed").n_unique())
    details = (
        f"Protocol: {len(runs)} vibrated-fault scans (`granfault vibrated-fault scan`), baths η = "
        f"{', '.join(f'{e:g}' for e in agree)}, {seeds} seed(s) each; μ is the seed mean with the larger of the "
        "seeds' standard error and the block error. Eq. 3.9 is read as angular (2πf1 = ...), with M_p the gouge "
        "mass and the bath's η, as on docs/results/vibration.md.",
        " ".join(lines),
        f"Rule: per η, the onset is the first f at which μ lies below the unvibrated μ by more than {K_SIGMA:g} "
        f"combined standard errors and by {DROP_MIN:.0%} at least; Eq. 3.9 agrees when its f1 lies within one "
        "grid step of that point (between its neighbours). Reproduced if it agrees at every η, partly if at some, "
        "not reproduced if μ does not drop at η = 0 or Eq. 3.9 agrees nowhere.",
    )
    fig = _fault_figure(ctx, df, means, runs, "V1", "⟨μ⟩(f) of the vibrated fault per bath η, Eq. 3.9's f1 dashed")
    return Verdict("V1", verdict, summary, tuple(numbers), details, (fig,))


def _v2(ctx: Context, df: pl.DataFrame, means: pl.DataFrame, runs: dict[str, Any]) -> Verdict:
    g = means.filter(pl.col("eta") == 0)
    st, vib = g.filter(pl.col("f") == 0), g.filter(pl.col("f") > 0).sort("f")
    if vib.height < 3:
        return Verdict("V2", "undecided", f"too few frequencies at η = 0 ({vib.height} < 3)")
    f, mu, err = (vib.get_column(c).to_numpy() for c in ("f", "mu", "err"))
    n = int(vib["n"].to_numpy().min())
    k = int(np.argmin(mu))
    f2_ang = float(vib["f2_theory"][0])
    readings = {"literal": 2 * math.pi * f2_ang, "angular": f2_ang}
    recovers = k < len(f) - 1 and mu[-1] - mu[k] > K_SIGMA * math.hypot(err[-1], err[k])
    mids = _midpoints(df)
    mids = mids[np.isfinite(mids)]
    mid = float(mids.mean()) if len(mids) else math.nan
    mid_err = float(mids.std(ddof=1) / math.sqrt(len(mids))) if len(mids) > 1 else None
    at_min = {r: within_step(f, k, v) for r, v in readings.items()}
    at_mid = {r: math.isfinite(mid) and 1 / MIDPOINT_FACTOR <= mid / v <= MIDPOINT_FACTOR for r, v in readings.items()}
    best = max(readings, key=lambda r: (at_min[r] + at_mid[r], at_min[r]))
    verdict = v2_rule(recovers=bool(recovers), minimum_at_f2=at_min[best], midpoint_at_f2=at_mid[best])
    mu0 = float(st["mu"][0]) if st.height else math.nan
    numbers = (Number("minimum μ (η = 0)", float(mu[k]), float(err[k]), "", n),
               Number("f of the minimum", float(f[k]), None, "1/time"),
               Number("Eq. 3.10 f2, literal", readings["literal"], None, "1/time"),
               Number("Eq. 3.10 f2, angular", readings["angular"], None, "1/time"),
               Number("recovery midpoint (seed mean)", mid, mid_err, "1/time", len(mids)),
               Number("midpoint / literal f2", mid / readings["literal"], None, ""),
               Number(f"μ at the highest f ({f[-1]:g}) / unvibrated μ", float(mu[-1]) / mu0, None, "", n))
    others = []
    for (eta,), h in means.filter((pl.col("eta") > 0) & (pl.col("f") > 0)).group_by(["eta"], maintain_order=True):
        j = int(np.argmin(h.get_column("mu").to_numpy()))
        others.append(f"η = {eta:g}: minimum {h['mu'][j]:.3g} at f = {h['f'][j]:g}")
    summary = (f"η = 0: minimum μ = {mu[k]:.3g} ± {err[k]:.2g} at f = {f[k]:g} (Eq. 3.10: {readings['literal']:.3g} "
               f"literal, {readings['angular']:.3g} angular); "
               + (f"recovers to {mu[-1]:.3g} at f = {f[-1]:g}, midpoint {mid:.3g} = "
                  f"{mid / readings[best]:.2g} × the {best} f2" if recovers else "no significant recovery"))
    details = (
        f"Protocol: the η = 0 scans of V1 ({n} seed(s)); the recovery midpoint is where μ climbs back through "
        "half-way between the minimum and the unvibrated μ (`detect_friction_drop`), per seed. " + "; ".join(others)
        + ".",
        f"Rule: μ recovers if μ at the highest f exceeds the minimum by more than {K_SIGMA:g} combined standard "
        "errors. For each reading of Eq. 3.10 (literal, and as 2πf2) the minimum is at f2 when f2 lies within one "
        f"grid step of it, and the midpoint is at f2 within a factor {MIDPOINT_FACTOR:g}; the reading that "
        "agrees best is kept. Reproduced: it recovers with both at f2; partly: with one; otherwise not reproduced.",
    )
    fig = _fault_figure(ctx, df, means, runs, "V2", "⟨μ⟩(f) of the vibrated fault; Eq. 3.10's f2 in both readings")
    return Verdict("V2", verdict, summary, numbers, details, (fig,))


# --- the vane: V3 -------------------------------------------------------------------------------------
def v3_curve(v: np.ndarray, err: np.ndarray) -> dict[str, Any]:
    """Slow–fast–slow of one ω(f) curve (sorted by f): the peak against the lowest and the highest
    f, each significant (K_SIGMA) and by FAST_FACTOR at least."""
    k = int(np.argmax(v))

    def contrast(i: int) -> bool:
        return bool(v[k] - v[i] > K_SIGMA * math.hypot(err[k], err[i]) and v[k] >= FAST_FACTOR * max(v[i], 0.0))

    return {"peak": k, "rise": k > 0 and contrast(0), "fall": k < len(v) - 1 and contrast(len(v) - 1)}


def v3_rule(curves: Sequence[dict[str, Any]]) -> str:
    """Reproduced if every amplitude's curve rises and falls, partly if some do or every curve
    does one of them, not reproduced otherwise."""
    both = [c["rise"] and c["fall"] for c in curves]
    if curves and all(both):
        return "reproduced"
    if any(both) or (curves and all(c["rise"] or c["fall"] for c in curves)):
        return "partly"
    return "not reproduced"


def _v3(ctx: Context) -> Verdict:
    from granfault.figures import axes_or_new
    from granfault.vibration.plots import plot_vane
    from granfault.vibration.scan import averaged, transitions_table

    df, runs = _read(_dirs(ctx, "vane-"), "scan.parquet")
    if df is None:
        return Verdict("V3", "not attempted", "no vane scan at this level")
    avg = averaged(df)
    tr = transitions_table(df)
    curves, numbers, lines = [], [], []
    seeds = int(df.filter(pl.col("seed") >= 0).get_column("seed").n_unique())
    for (a,), g in avg.group_by(["A"], maintain_order=True):
        g = g.sort("f")
        v, err, r = (g.get_column(c).to_numpy() for c in ("v", "v_err", "f_over_f1"))
        c = v3_curve(v, err)
        curves.append(c)
        k = c["peak"]
        t = tr.filter(pl.col("A") == a)
        f1r, f2r = float(t["f1_measured_over_theory"][0]), float(t["f2_over_f1"][0])
        numbers += [Number(f"ω at {r[0]:g} f1 (A = {a:g})", float(v[0]), float(err[0]), "rad/time", seeds),
                    Number(f"peak ω at {r[k]:g} f1 (A = {a:g})", float(v[k]), float(err[k]), "rad/time", seeds),
                    Number(f"ω at {r[-1]:g} f1 (A = {a:g})", float(v[-1]), float(err[-1]), "rad/time", seeds),
                    Number(f"measured f1 / Eq. 3.11 (A = {a:g})", f1r, None, "", seeds),
                    Number(f"measured f2 / f1 Eq. 3.11 (A = {a:g})", f2r, None, "", seeds)]
        lines.append(f"A = {a:g}: ω = {v[0]:.2g} at {r[0]:g} f1, peak {v[k]:.2g} ± {err[k]:.1g} at {r[k]:g} f1 "
                     f"({v[k] / max(v[0], 1e-12):.0f}× faster), {v[-1]:.2g} at {r[-1]:g} f1 "
                     f"({v[k] / max(v[-1], 1e-12):.0f}× slower)")
    verdict = v3_rule(curves)
    details = (
        f"Protocol: the vane (3 × 2 blade, τ = 15 m g d) in the lidded bed, e = 0.8, {len(curves)} amplitude(s), "
        f"{seeds} seed(s); ω is the seed mean with the larger of the seeds' spread and the block error.",
        f"Rule: a curve is slow–fast–slow when its peak ω exceeds ω at the lowest and at the highest f by more "
        f"than {K_SIGMA:g} combined standard errors and by a factor {FAST_FACTOR:g} each. Reproduced if every "
        "amplitude's curve is; partly if some are, or each curve shows one of the two contrasts; otherwise not "
        "reproduced. f1 and f2 (v/v_max through 0.2 rising, 0.5 falling) are quoted, not judged.",
    )
    fig = plot_vane(df, axes_or_new(size=(6, 4.5)))
    fig.tight_layout()
    ref = ctx.figure(fig, "v3_vane_omega_f", avg.select("A", "e_g", "e_b", "f", "f_over_f1", "v", "v_err"),
                     "the vane's ω against f, Eq. 3.11's f1 dashed (review Fig. 5)", _meta(runs))
    return Verdict("V3", verdict, "; ".join(lines), tuple(numbers), details, (ref,))


# --- the cross probe: V4, V5 --------------------------------------------------------------------------
def v4_rule(ratio: np.ndarray, err: np.ndarray, a: np.ndarray, e_g: np.ndarray, e_b: np.ndarray) -> tuple[str, dict]:
    """V4 from r = f1_measured/f1_Eq.3.11 per curve (``err``: standard error over seeds, NaN with
    one seed), the curves' amplitudes and restitutions. Not reproduced if some r lies outside
    [1/COLLAPSE_BAND, COLLAPSE_BAND] by more than K_SIGMA errors. Returns the verdict and the facts
    behind it: ``spread`` (max/min r), ``offset`` (some r differs from 1 beyond K_SIGMA), ``e_trend``
    (at some A two same-e curves differ beyond K_SIGMA), ``a_shift`` (the mean r of two
    amplitudes differ beyond K_SIGMA)."""
    facts: dict[str, Any] = {"n": len(ratio)}
    if len(ratio) == 0 or not np.all(np.isfinite(ratio)):
        return "not reproduced", {**facts, "missing": int(np.sum(~np.isfinite(ratio)))}
    facts.update(spread=float(ratio.max() / ratio.min()), low=float(ratio.min()), high=float(ratio.max()))
    margin = K_SIGMA * np.nan_to_num(err)  # one seed: no margin
    if np.any(ratio + margin < 1 / COLLAPSE_BAND) or np.any(ratio - margin > COLLAPSE_BAND):
        return "not reproduced", {**facts, "outside": True}
    if not np.all(np.isfinite(err)):
        return "undecided", {**facts, "why": "fewer than 2 seeds per curve: offsets cannot be resolved"}
    facts["offset"] = bool(np.any(np.abs(ratio - 1) > K_SIGMA * err))
    trend = False
    same = e_g == e_b
    for amp in np.unique(a):
        m = same & (a == amp)
        if m.sum() >= 2:
            i, j = int(np.argmax(np.where(m, ratio, -np.inf))), int(np.argmin(np.where(m, ratio, np.inf)))
            trend |= bool(ratio[i] - ratio[j] > K_SIGMA * math.hypot(err[i], err[j]))
    facts["e_trend"] = trend
    # the mean ratio of each amplitude and its standard error
    per_a = [(float(ratio[a == amp].mean()), math.sqrt(float((err[a == amp] ** 2).sum())) / int((a == amp).sum()))
             for amp in np.unique(a)]
    hi, lo = max(per_a), min(per_a)
    facts["a_shift"] = bool(len(per_a) > 1 and hi[0] - lo[0] > K_SIGMA * math.hypot(hi[1], lo[1]))
    resolved = facts["offset"] or facts["e_trend"] or facts["a_shift"]
    return ("partly" if resolved else "reproduced"), facts


def zero_intercept_fit(x: np.ndarray, y: np.ndarray, w: np.ndarray) -> dict[str, float]:
    """Weighted least squares of y = b x (w = 1/σ²): b, its error and χ²/dof."""
    b = float((w * x * y).sum() / (w * x * x).sum())
    dof = len(x) - 1
    chi2 = float((w * (y - b * x) ** 2).sum())
    return {"slope0": b, "slope0_err": float(1 / math.sqrt((w * x * x).sum())),
            "chi2_dof0": chi2 / dof if dof else math.nan}


def f2_fits(tr: pl.DataFrame) -> pl.DataFrame:
    """Per (k_n, A) with at least MIN_RESTITUTIONS e_g = e_b curves whose f2 was found and at least
    one with a seed error: the fits f2/f1 = a + b/(1 − e²) and f2/f1 = b/(1 − e²) (f1 of Eq. 3.11),
    weighted by the seeds' standard error of f2 (a point without one gets its group's largest)."""
    from granfault.vibration.theory import dissipation_factor, fit_f2_dissipation

    same = tr.filter((pl.col("e_g") == pl.col("e_b")) & pl.col("f2_over_f1").is_finite()).sort("kn", "A", "e_g")
    rows = []
    for (kn, a), g in same.group_by(["kn", "A"], maintain_order=True):
        sig = (g["f2_seed_sem"] / g["f1_theory"]).to_numpy()
        ok = np.isfinite(sig) & (sig > 0)
        if g.height < MIN_RESTITUTIONS or not ok.any():
            continue
        w = 1 / np.where(ok, sig, sig[ok].max()) ** 2
        e, y = g["e_g"].to_numpy(), g["f2_over_f1"].to_numpy()
        rows.append({"kn": kn, "A": a, "n": g.height, **fit_f2_dissipation(e, y, weights=w),
                     **zero_intercept_fit(dissipation_factor(e), y, w)})
    return pl.DataFrame(rows)


def v5_rule(chi2_dof: Sequence[float], review_group: int | None) -> str:
    """V5 from the zero-intercept χ²/dof per (k_n, A) group; ``review_group`` is the index of the
    review's k_n = 2000, A = 0.05 group. Reproduced if the law is accepted there, partly if only
    elsewhere, not reproduced if nowhere."""
    accepted = [c <= CHI2_DOF_MAX for c in chi2_dof]
    if review_group is not None and accepted[review_group]:
        return "reproduced"
    return "partly" if any(accepted) else "not reproduced"


def _cross(ctx: Context) -> tuple[pl.DataFrame | None, dict[str, Any]]:
    return _read(_dirs(ctx, "bed-"), "scan.parquet")


def _v4(ctx: Context, df: pl.DataFrame, tr: pl.DataFrame, runs: dict[str, Any]) -> Verdict:
    from granfault.figures import axes_or_new
    from granfault.vibration.plots import plot_fig6
    from granfault.vibration.scan import averaged, transitions_table

    t = tr.filter(pl.col("kn") == 2000).sort("A", "e_g", "e_b")
    ratio = t["f1_measured_over_theory"].to_numpy()
    err = (t["f1_seed_sem"] / t["f1_theory"]).to_numpy()
    verdict, facts = v4_rule(ratio, err, t["A"].to_numpy(), t["e_g"].to_numpy(), t["e_b"].to_numpy())
    seeds = int(df.filter(pl.col("kn") == 2000).filter(pl.col("seed") >= 0)["seed"].n_unique())
    numbers = [Number(f"f1/Eq. 3.11, A = {r['A']:g}, (e_g, e_b) = ({r['e_g']:g}, {r['e_b']:g})",
                      float(r["f1_measured_over_theory"]), None if not math.isfinite(s) else float(s), "", seeds)
               for r, s in zip(t.iter_rows(named=True), err)]
    forces = []
    for d in _dirs(ctx, "force-"):
        fdf, fruns = _read([d], "scan.parquet")
        assert fdf is not None
        force = float(fruns[d.name].get("base", {}).get("force", math.nan))
        row = transitions_table(fdf).row(0, named=True)
        sem = row["f1_seed_sem"] / row["f1_theory"]
        numbers.append(Number(f"f1/Eq. 3.11 at F = {force:g} m g (A = 0.05, e = 0.8)",
                              float(row["f1_measured_over_theory"]), None if not math.isfinite(sem) else float(sem),
                              "", int(row["f1_seed_n"])))
        forces.append(f"F = {force:g}: {row['f1_measured_over_theory']:.3g}")
    if "spread" in facts:
        summary = (f"f1/Eq. 3.11 = {facts['low']:.3g}–{facts['high']:.3g} over {facts['n']} curves at k_n = 2000 "
                   f"(spread ×{facts['spread']:.3g})")
        flags = [text for k, text in (("offset", "an offset from Eq. 3.11"), ("e_trend", "an e-dependence"),
                                      ("a_shift", "an A-shift")) if facts.get(k)]
        summary += (f"; resolved beyond {K_SIGMA:g}σ: " + ", ".join(flags)) if flags else ""
        summary += f"; {facts['why']}" if "why" in facts else ""
    else:
        summary = f"f1 not found on {facts.get('missing', 0)} of {facts['n']} curves"
    details = (
        f"Protocol: the cross probe (F = 20 m g) in the lidded bed, k_n = 2000, {len(t)} curves "
        f"(amplitudes {', '.join(f'{x:g}' for x in np.unique(t['A'].to_numpy()))}; "
        f"{int((t['e_g'] != t['e_b']).sum())} of them with e_g ≠ e_b), "
        f"{seeds} seed(s); f1 is where the seed-mean v/v_max first rises through 0.2, its error the standard error "
        "of the per-seed f1." + (f" Force scans (not judged): {'; '.join(forces)}." if forces else ""),
        f"Rule: the curves collapse at Eq. 3.11 if every f1_measured/f1_Eq.3.11 lies within a factor "
        f"{COLLAPSE_BAND:g} of 1, or outside it by less than {K_SIGMA:g} standard errors (otherwise not "
        "reproduced). Reproduced if, "
        f"in addition, no ratio differs from 1 by more than {K_SIGMA:g} standard errors, and neither the e_g = e_b "
        "curves of one A (e-dependence) nor the mean ratios of the amplitudes (A-shift) differ beyond that; "
        "partly if such an offset or trend is resolved; undecided when there are no seed errors (one seed).",
    )
    cross = averaged(df.filter(pl.col("kn") == 2000))
    fig = plot_fig6(cross, axes_or_new(size=(7, 5)))
    fig.tight_layout()
    ref = ctx.figure(fig, "v4_fig6_v_over_vmax", cross.select("A", "e_g", "e_b", "kn", "f", "f_over_f1", "v", "v_err",
                                                              "v_over_vmax"),
                     "v/v_max against f/f1 (Eq. 3.11) for every curve at k_n = 2000 (review Fig. 6)", _meta(runs))
    return Verdict("V4", verdict, summary, tuple(numbers), details, (ref,))


def _v5(ctx: Context, df: pl.DataFrame, tr: pl.DataFrame, runs: dict[str, Any]) -> Verdict:
    from granfault.figures import axes_or_new
    from granfault.vibration.plots import plot_f2_dissipation

    fits = f2_fits(tr)
    same = tr.filter(pl.col("e_g") == pl.col("e_b")).sort("kn", "A", "e_g")
    numbers = [Number(f"f2/f1, k_n = {r['kn']:g}, A = {r['A']:g}, e = {r['e_g']:g}", float(r["f2_over_f1"]),
                      float(r["f2_seed_sem"] / r["f1_theory"]) if math.isfinite(r["f2_seed_sem"]) else None, "",
                      int(r["f2_seed_n"]))
               for r in same.iter_rows(named=True)]
    if fits.height == 0:
        n_e = int(same.group_by("kn", "A").len()["len"].to_numpy().max()) if same.height else 0
        return Verdict("V5", "undecided", f"no (k_n, A) with ≥ {MIN_RESTITUTIONS} restitutions whose f2 has a seed "
                       f"error (at most {n_e} restitutions; seeds ≥ 2 needed)", tuple(numbers))
    review = [i for i, r in enumerate(fits.iter_rows(named=True)) if r["kn"] == 2000 and r["A"] == 0.05]
    verdict = v5_rule(fits["chi2_dof0"].to_list(), review[0] if review else None)
    parts = []
    for r in fits.iter_rows(named=True):
        numbers += [Number(f"χ²/dof of f2/f1 = b/(1 − e²), k_n = {r['kn']:g}, A = {r['A']:g}", r["chi2_dof0"], None,
                           "", r["n"]),
                    Number(f"fit a + b/(1 − e²): a (k_n = {r['kn']:g}, A = {r['A']:g})", r["intercept"],
                           r["intercept_err"], "", r["n"]),
                    Number(f"fit a + b/(1 − e²): b (k_n = {r['kn']:g}, A = {r['A']:g})", r["slope"], r["slope_err"],
                           "", r["n"]),
                    Number(f"fit a + b/(1 − e²): R² (k_n = {r['kn']:g}, A = {r['A']:g})", r["r2"], None, "", r["n"])]
        parts.append(f"k_n = {r['kn']:g}, A = {r['A']:g}: χ²/dof = {r['chi2_dof0']:.3g}")
    summary = "zero-intercept law f2/f1 = b/(1 − e²): " + "; ".join(parts)
    details = (
        "Protocol: the e_g = e_b cross curves of V4 and, at the standard level, of the stiffness scans "
        "(k_n = 2·10⁴, 2·10⁵, 2·10⁶); f2 is where v/v_max falls through 0.5 for the last time, f1 Eq. 3.11's, "
        "the errors the standard error of the per-seed f2.",
        f"Rule: per (k_n, A) with at least {MIN_RESTITUTIONS} restitutions, f2/f1 = b/(1 − e²) is fitted without "
        f"an intercept, weighted by 1/σ²; the law is accepted where χ²/dof ≤ {CHI2_DOF_MAX:g}. Reproduced if it is "
        "accepted for the review's bed (k_n = 2000, A = 0.05), partly if only for another (k_n, A), not reproduced "
        "if nowhere. The fit with an intercept is quoted, not judged.",
    )
    ax = axes_or_new(size=(6, 4.5))
    fig = plot_f2_dissipation(df, ax)
    xx = np.linspace(0.0, ax.get_xlim()[1], 20)
    # the plot colours its (A, k_n) groups in this order
    groups = sorted({(r["A"], r["kn"]) for r in same.filter(pl.col("f2_over_f1").is_finite()).iter_rows(named=True)})
    for r in fits.iter_rows(named=True):  # the law under test: no intercept, dashed
        ax.plot(xx, r["slope0"] * xx, "--", color=f"C{groups.index((r['A'], r['kn']))}", lw=1,
                label=f"{r['slope0']:.2g}/(1-e²), χ²/dof = {r['chi2_dof0']:.3g} (k_n={r['kn']:g}, A={r['A']:g})")
    ax.legend(fontsize=6)
    fig.tight_layout()
    ref = ctx.figure(fig, "v5_f2_over_f1", same.select("kn", "A", "e_g", "f1_theory", "f2_measured", "f2_seed_sem",
                                                       "f2_seed_n", "f2_over_f1"),
                     "f2/f1 against 1/(1 − e²) for e_g = e_b (review Fig. 6, inset)", _meta(runs))
    return Verdict("V5", verdict, summary, tuple(numbers), details, (ref,))


def verdicts(ctx: Context) -> list[Verdict]:
    """V1–V5 from the finished scans (see the module docstring)."""
    from granfault.vibration.scan import transitions_table

    out: list[Verdict] = []
    fdf, fruns = _read(_dirs(ctx, "fault-"), "mu_scan.parquet")
    if fdf is None:
        out += [Verdict(c, "not attempted", "no vibrated-fault scan at this level") for c in ("V1", "V2")]
    else:
        means = fault_means(fdf)
        out += [_v1(ctx, fdf, means, fruns), _v2(ctx, fdf, means, fruns)]
    out.append(_v3(ctx))
    df, runs = _cross(ctx)
    if df is None:
        out += [Verdict(c, "not attempted", "no cross-probe scan at this level") for c in ("V4", "V5")]
    else:
        tr = transitions_table(df)
        out += [_v4(ctx, df, tr, runs), _v5(ctx, df, tr, runs)]
    return out


STUDY = Study("vibration", "Vibrated media: the vibrated fault, the vane and the cross probe (§3b–c)", CLAIMS,
              tasks, verdicts)
