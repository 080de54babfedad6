"""Endogenous oscillations of V = 0 replicas before slips (review §4c(ii), §4d): claims E1–E6.

Tasks. One task per (seed, slip) of the base fault runs (:func:`~granfault.reproduce.studies.fault.base_runs`):
the k-th complete slip of ≥ 2 d with t_s ≥ 40 of the run (the targets of docs/results/endogenous.md),
``granfault endogenous run`` with the drive stopped (V = 0) into ``v0/`` and, at standard and full,
the same slip with the drive kept (``--keep-drive``) into ``driven/``. The task re-runs the fault
to the branch times once (the states are cached in the task directory, so a killed task resumes
there, and are deleted when it is done). Then ``endogenous/pool`` runs ``granfault endogenous
pool`` over all slips (means ± standard errors over slips) at the measured ω_AF = 3.96
(:data:`OMEGA_AF`), with Eq. 4.1 of the measured gap beside it. Windows are 40 time units sampled
every 0.02; P+ (α = 0.05, τ = 10) at ω_AF.

=========  =======================  ==================================================================
level      slips                    replicas per slip
=========  =======================  ==================================================================
quick      the first of seeds 1, 2  V = 0 at leads 30, 20, 5, 1 and t_e + 5; P+ at 20, 5; positions
                                    at 30 (no driven run: E1–E6 undecided, fewer than 4 slips)
standard   the first 5 of seeds     the page's: V = 0 at leads 1–40 (15) and t_e + 1, 5, 20, 60; P+ at
           1, 2 (10 slips)          20, 5; positions at 30, 20, 5; driven at 40 … 1 (9) and t_e + 5, 20
full       the first 5 of seeds     as standard
           1–4 (20 slips)
=========  =======================  ==================================================================

Verdicts follow docs/results/endogenous.md: every number is a mean over slips ± its standard
error, and a part of a claim holds only beyond two standard errors. Each rule is stated in its
verdict's details; the rule functions (:func:`e1` … :func:`e6`) take the CSV tables that
``endogenous pool`` writes (:func:`read_pool`), so the page's own tables give the page's verdicts.
"""

from __future__ import annotations

import json
import math
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import polars as pl

from granfault.reproduce.plan import Context, FigureRef, Number, Study, Task, Verdict
from granfault.reproduce.studies.fault import base_runs
from granfault.reproduce.tasks import command

__all__ = ["CLAIMS", "OMEGA_AF", "PROTOCOLS", "STUDY", "e1", "e2", "e3", "e4", "e5", "e6", "pool_task",
           "read_pool", "slip_task", "target_slip", "tasks", "verdicts"]

CLAIMS = ("E1", "E2", "E3", "E4", "E5", "E6")

#: ω_AF measured on this fault (rad per time unit): the mean ringing frequency of the top plate of
#: the paper fault at t = 1000 of seeds 1 and 2 (docs/results/response.md, response/omega_af_paper.csv),
#: 1.26π; Eq. 4.1 gives 1.32π with the nominal W and 1.22π with the measured gap.
OMEGA_AF = 3.96
#: The targets: complete slips of at least MIN_SIZE (d) that start at t_s ≥ MIN_START (so that
#: the largest lead, 40, branches after t = 0), taken in the catalogue's order.
MIN_SIZE = 2.0
MIN_START = 40.0
#: Replicas per slip at each level: V = 0 leads t_s − t, delays t − t_e after the slip's end,
#: P+ leads, leads with grain positions, and the driven run's leads and delays (None: no driven run).
PROTOCOLS: dict[str, dict[str, Any]] = {
    "quick": {"ranks": 1, "leads": (30, 20, 5, 1), "after": (5,), "perturbed": (20, 5), "trajectory": (30,),
              "driven": None},
    "standard": {"ranks": 5, "leads": (1, 2, 3, 4, 5, 6, 8, 10, 12, 14, 17, 20, 25, 30, 40),
                 "after": (1, 5, 20, 60), "perturbed": (20, 5), "trajectory": (30, 20, 5),
                 "driven": {"leads": (40, 30, 25, 20, 10, 5, 3, 2, 1), "after": (5, 20)}},
}
PROTOCOLS["full"] = PROTOCOLS["standard"]
#: Sampled time per replica (the page's window: resolution 0.05π).
WINDOW = 40.0
#: Cost model (CPU s on one thread): the fault re-run at ~45 time units per s, the k-th target
#: slip near t ≈ 1000 (k + 1), and ~5 s per replica (sampling and analysis; the page's 100–150 s
#: for 21 replicas). Measured at the quick level: 2 slips, 7 replicas each, ~160 CPU s in all.
RERUN_RATE = 45.0
SLIP_SPACING = 1000.0
REPLICA_COST = 5.0

# --- rule thresholds ---------------------------------------------------------------------------
#: Fewest slips for a verdict: a standard error from fewer than 4 slips is itself uncertain by
#: more than ±40 %, too loose for a rule at two standard errors.
MIN_SLIPS = 4
#: Standard errors a difference or a bound must clear to count.
SIGMAS = 2.0
#: Smallest oscillation of C(t, t') that counts as "C oscillates", as its amplitude 2|Ĉ| (a unit
#: cosine gives |Ĉ| = 1/2) relative to C(t, t) = 1: a 5 % ripple is what panels of C against t'
#: show by eye; below it C is its slow decay and swings.
OSC_AMPLITUDE = 0.05
#: Selectivity (|Ĉ(ω)| over the median of the spectrum in 0.3π–4π) above which ω is a line, not noise.
LINE_SELECTIVITY = 3.0
#: Leads (t_s − t) that are "just before" the slip (E1, the page's leads 1–5), "at the slip" (E2:
#: the peak of |Ĉ(ω_AF)| must be at a lead ≤ 3) and "far" (> 20, the pool's far bucket).
JUST_BEFORE = 5.0
AT_SLIP = 3.0
FAR = 20.0
#: The review's threshold for rattlers (E3).
RATTLER_MAX = 0.10
#: E4: a majority of the backbone's major axes within 30° of x; an orbit's third axis below 30 %
#: of its major (planar; isotropic noise gives ~0.6); a majority of x motions within 15 % of ω_AF.
ALONG_X_MIN = 0.5
PLANARITY_MAX = 0.3
AF_GRAINS_MIN = 0.5
#: E5: "sharply peaked at 90°": at least twice the isotropic weight in 80–100° (0.174).
ISOTROPIC_NEAR_90 = 0.174
PEAK_FACTOR = 2.0
#: The leads of Fig. 12: far from (20) and close to (5) the slip.
LEAD_FAR, LEAD_NEAR = 20.0, 5.0
#: Labels of the pool's ω_AF marks and its frequencies off ω_AF.
AF_LABEL = "ω_AF measured"
AF_LABELS = ("ω_AF measured", "ω_AF Eq. 4.1 (gap)", "ω_AF Eq. 4.1 (W)")
OFF_LABELS = ("ω = π/2", "ω = 0.6π", "ω = 2π", "ω = 3π")


# --- tasks -------------------------------------------------------------------------------------
def target_slip(slips: pl.DataFrame, rank: int) -> dict[str, Any]:
    """The ``rank``-th (1-based) complete slip of ≥ MIN_SIZE with t_s ≥ MIN_START of a slip
    catalogue: ``{"slip", "t_s", "t_end", "size"}``; RuntimeError when the run has fewer."""
    rows = slips.with_row_index("slip").filter(pl.col("complete") & (pl.col("size") >= MIN_SIZE)
                                              & (pl.col("t_start") >= MIN_START))
    if rows.height < rank:
        raise RuntimeError(f"the run has {rows.height} complete slip(s) of >= {MIN_SIZE} d after t = {MIN_START}, "
                           f"not {rank}: run it longer")
    r = rows.row(rank - 1, named=True)
    return {"slip": int(r["slip"]), "t_s": float(r["t_start"]), "t_end": float(r["t_end"]), "size": float(r["size"])}


def _csv(xs: Sequence[float]) -> str:
    return ",".join(f"{x:g}" for x in xs)


def slip_task(out: Path, inputs: Mapping[str, Path], threads: int, *, run: str, rank: int, leads: Sequence[float],
              after: Sequence[float], perturbed: Sequence[float], trajectory: Sequence[float],
              driven: Mapping[str, Sequence[float]] | None = None, omega_p: float = OMEGA_AF,
              window: float = WINDOW) -> None:
    """The replicas of the ``rank``-th target slip of the fault run ``inputs[run]``:
    ``granfault endogenous run`` into ``out/v0`` (V = 0) and, with ``driven``, ``--keep-drive``
    into ``out/driven``; ``out/slip.json`` says which slip. Resumable: each finished part is kept
    (a ``.done`` marker) and the branch states are cached in ``out/branch_states`` until the end."""
    from granfault.tables import read_parquet

    src = inputs[run]
    slip = target_slip(read_parquet(src / "slips.parquet")[0], rank)
    (out / "slip.json").write_text(json.dumps({"run": run, "rank": rank, **slip}, indent=1))
    cache = out / "branch_states"
    common = ["--slip", slip["slip"], "--omega-p", omega_p, "--window", window, "--threads", threads,
              "--cache-dir", cache]
    parts = [("v0", ["--leads", _csv(leads), "--after", _csv(after), "--perturbed-leads", _csv(perturbed),
                     "--trajectory-leads", _csv(trajectory)])]
    if driven is not None:
        parts.append(("driven", ["--keep-drive", "--leads", _csv(driven["leads"]), "--after", _csv(driven["after"]),
                                 "--perturbed-leads", "", "--trajectory-leads", ""]))
    for name, args in parts:
        marker = out / f"{name}.done"
        if marker.is_file():
            continue
        if (out / name).exists():  # killed in this part: start it again
            shutil.rmtree(out / name)
        command([str(a) for a in ("endogenous", "run", src, *common, *args, "--out", out / name)])
        marker.write_text("")
    shutil.rmtree(cache, ignore_errors=True)


def pool_task(out: Path, inputs: Mapping[str, Path], threads: int, *, slips: Sequence[str], runs: Sequence[str],
              omega_af: float = OMEGA_AF) -> None:
    """``granfault endogenous pool`` over the slip tasks ``slips`` into ``out/pool`` (V = 0) and
    ``out/driven`` (when the slips have driven runs), at ``omega_af`` and Eq. 4.1 with the gap
    of the fault runs ``runs`` (mean over them); ``out/slips.csv`` lists the slips."""
    from granfault.cli import rundir
    from granfault.replicas.response import omega_af_eq41

    infos = [rundir.read_run(inputs[r])[1] for r in runs]
    gap = sum(omega_af_eq41(width=i["preparation"]["gap"], kn=i["params"]["kn"]) for i in infos) / len(infos)
    pl.DataFrame([{"task": s, **json.loads((inputs[s] / "slip.json").read_text())} for s in slips]) \
        .write_csv(out / "slips.csv")
    for name, sub in (("pool", "v0"), ("driven", "driven")):
        dirs = [inputs[s] / sub for s in slips if (inputs[s] / sub).is_dir()]
        if dirs:
            command([str(a) for a in ("endogenous", "pool", *dirs, "--omega-af", omega_af, "--omega-gap",
                                      round(gap, 4), "--out", out / name)])


def _seed(run: str) -> int:
    return int(run.rsplit("seed", 1)[1])


def tasks(level: str) -> list[Task]:
    p = PROTOCOLS[level]
    runs = base_runs(level)
    n_rep = len({*p["leads"], *p["perturbed"], *p["trajectory"]}) + len(p["after"]) + len(p["perturbed"])
    if p["driven"] is not None:
        n_rep += len(p["driven"]["leads"]) + len(p["driven"]["after"])
    params = {k: p[k] for k in ("leads", "after", "perturbed", "trajectory", "driven")}
    out = [Task(f"endogenous/seed{_seed(run)}-large{k}", "granfault.reproduce.studies.endogenous:slip_task",
                {"run": run, "rank": k, **params}, needs=(run,),
                cost=SLIP_SPACING * (k + 1) / RERUN_RATE + REPLICA_COST * n_rep, resumable=True)
           for run in runs for k in range(1, p["ranks"] + 1)]
    names = tuple(t.name for t in out)
    out.append(Task("endogenous/pool", "granfault.reproduce.studies.endogenous:pool_task",
                    {"slips": list(names), "runs": runs}, needs=(*names, *runs), cost=5.0 * len(names)))
    return out


# --- reading the pooled tables -----------------------------------------------------------------
def read_pool(directory: str | Path) -> dict[str, pl.DataFrame]:
    """The CSV tables of ``granfault endogenous pool`` in ``directory``, by name (``chat_pooled``,
    ``lines_per_slip``, ``angle_fractions_pooled``, ...)."""
    return {f.stem: pl.read_csv(f) for f in sorted(Path(directory).glob("*.csv"))}


def _one(df: pl.DataFrame, what: str, **where: Any) -> dict[str, Any]:
    """The row of ``df`` where every column of ``where`` equals its value (floats within 1e-6)."""
    cond = pl.lit(True)
    for k, v in where.items():
        cond = cond & (((pl.col(k) - v).abs() < 1e-6) if isinstance(v, (int, float)) else (pl.col(k) == v))
    rows = df.filter(cond)
    if rows.height != 1:
        raise KeyError(f"{what}: {rows.height} rows where {where}")
    return rows.row(0, named=True)


def _se(row: Mapping[str, Any], col: str) -> float:
    """The standard error ``col_se`` of a pooled row (NaN for one slip)."""
    v = row.get(f"{col}_se")
    return float("nan") if v is None else float(v)


def _diff(a: Mapping[str, Any], b: Mapping[str, Any], col: str) -> tuple[float, float]:
    """a − b of the pooled means of ``col`` and its standard error (independent errors)."""
    return float(a[f"{col}_mean"]) - float(b[f"{col}_mean"]), math.hypot(_se(a, col), _se(b, col))


def _num(name: str, row: Mapping[str, Any], col: str, unit: str = "", scale: float = 1.0) -> Number:
    return Number(name, scale * float(row[f"{col}_mean"]), scale * _se(row, col), unit, int(row["n_slips"]))


def _verdict(parts: Mapping[str, bool]) -> str:
    """reproduced when every part holds, not reproduced when none does, partly otherwise."""
    held = sum(bool(v) for v in parts.values())
    return "reproduced" if held == len(parts) else "not reproduced" if held == 0 else "partly"


def _parts_text(parts: Mapping[str, bool]) -> str:
    return "; ".join(f"{k}: {'yes' if v else 'no'}" for k, v in parts.items())


def _finish(claim: str, n: int, parts: Mapping[str, bool], numbers: Sequence[Number], rule: str,
            protocol: str) -> Verdict:
    """The verdict of ``parts`` (:func:`_verdict`), undecided below MIN_SLIPS slips."""
    if n < MIN_SLIPS:
        return Verdict(claim, "undecided", f"too few slips to decide: {n} (the rule needs >= {MIN_SLIPS}); "
                       + _parts_text(parts) + " (at two standard errors)", tuple(numbers), (rule, protocol))
    return Verdict(claim, _verdict(parts), _parts_text(parts) + f" ({n} slips, mean ± s.e.)", tuple(numbers),
                   (rule, protocol))


def _fewest(df: pl.DataFrame) -> int:
    """The fewest slips behind any row of a pooled table."""
    return int(df["n_slips"].to_numpy().min())


def _xyz_raw(df: pl.DataFrame) -> pl.DataFrame:
    return df.filter((pl.col("component") == "xyz") & (pl.col("reference") == "raw"))


def _bounds(chat: pl.DataFrame) -> pl.DataFrame:
    """``chat`` rows with the amplitude 2|Ĉ| of C's oscillation and its bounds at SIGMAS s.e."""
    se = pl.col("C_hat_se").fill_null(float("nan"))
    return chat.with_columns((2 * pl.col("C_hat_mean")).alias("amp"),
                             (2 * (pl.col("C_hat_mean") - SIGMAS * se)).alias("amp_lo"),
                             (2 * (pl.col("C_hat_mean") + SIGMAS * se)).alias("amp_hi"))


_PROTOCOL = ("Protocol: V = 0 replicas (the drive stopped) branched before and after the first complete slips of "
             f">= {MIN_SIZE:g} d with t_s >= {MIN_START:g} of each base fault run, {WINDOW:g} time units sampled "
             "every 0.02 (`granfault endogenous run`), pooled over slips (`granfault endogenous pool`; mean ± "
             f"standard error over slips) at the measured ω_AF = {OMEGA_AF} = {OMEGA_AF / math.pi:.2f}π "
             "(docs/results/response.md). The review's C: all grains, raw velocities (`xyz`, `raw`).")


def _protocol(level: str) -> str:
    """:data:`_PROTOCOL` with the slips and replicas of ``level``."""
    p = PROTOCOLS[level]
    runs = base_runs(level)
    text = (f" At the {level} level: the first {p['ranks']} such slip(s) of {', '.join(runs)} "
            f"({p['ranks'] * len(runs)} slips); V = 0 leads t_s − t = {_csv(p['leads'])}, after the slip's end "
            f"t − t_e = {_csv(p['after'])}; P+ at leads {_csv(p['perturbed'])}; grain positions at "
            f"{_csv(p['trajectory'])}; ")
    d = p["driven"]
    text += ("no driven run." if d is None else
             f"the driven run (V kept) at leads {_csv(d['leads'])} and t − t_e = {_csv(d['after'])}.")
    return _PROTOCOL + text


# --- E1 ----------------------------------------------------------------------------------------
def e1(pool: Mapping[str, pl.DataFrame]) -> Verdict:
    """C(t, t') irregular far before, oscillating at ω_AF just before, oscillating after."""
    chat = _bounds(_xyz_raw(pool["chat_pooled"]))
    n = _fewest(chat)
    before, after = chat.filter(pl.col("phase") == "before"), chat.filter(pl.col("phase") == "after")
    far = before.filter(pl.col("offset") > FAR)
    near_af = before.filter((pl.col("offset") <= JUST_BEFORE) & pl.col("label").is_in(AF_LABELS))
    lines = _one(_xyz_raw(pool["lines_pooled"]), "lines", bucket="near")
    f_top = far.sort("amp_hi", descending=True).row(0, named=True)
    j_top = near_af.sort("amp_lo", descending=True).row(0, named=True)
    a_top = after.sort("amp_lo", descending=True).row(0, named=True)
    parts = {
        "irregular far before (no oscillation of C ≥ 5 %)": f_top["amp_hi"] < OSC_AMPLITUDE,
        "oscillating at ω_AF just before": j_top["amp_lo"] >= OSC_AMPLITUDE and lines["line_inside_mean"] > 0.5,
        "oscillating after the slip": a_top["amp_lo"] >= OSC_AMPLITUDE,
    }
    nums = [Number(f"far before: largest oscillation 2|Ĉ| ({f_top['label']}, lead {f_top['offset']:g})",
                   f_top["amp"], 2 * _se(f_top, "C_hat"), "× C(t,t)", n),
            Number(f"just before (lead ≤ {JUST_BEFORE:g}): largest 2|Ĉ| at ω_AF ({j_top['label']}, "
                   f"lead {j_top['offset']:g})", j_top["amp"], 2 * _se(j_top, "C_hat"), "× C(t,t)", n),
            _num("just before (lead ≤ 20): slips whose maximum in 1.0–1.5π is a peak, not the window's edge",
                 lines, "line_inside"),
            Number(f"after the slip: largest oscillation 2|Ĉ| ({a_top['label']}, t − t_e = {a_top['offset']:g})",
                   a_top["amp"], 2 * _se(a_top, "C_hat"), "× C(t,t)", n)]
    rule = (f"Rule: C(t, t') oscillates at ω when the amplitude 2|Ĉ(t, ω)| of the review's C is at least "
            f"{OSC_AMPLITUDE:g} (a 5 % ripple of C(t, t) = 1) at {SIGMAS:g} standard errors, at the measured ω_AF, "
            "Eq. 4.1 (gap, W) and 0.5π, 0.6π, 2π, 3π. Far before (leads > 20) it is irregular when no frequency "
            f"reaches {OSC_AMPLITUDE:g} even at its upper bound; just before (leads ≤ {JUST_BEFORE:g}) it "
            "oscillates at ω_AF when an ω_AF mark clears the bound and, for most slips, the spectrum's maximum "
            "in 1.0–1.5π (leads ≤ 20) is a peak inside that window rather than its lower edge (the flank of a "
            "red spectrum); after the slip (t_e + delays) it keeps oscillating when any frequency clears the "
            "bound (the review does not say at which ω). All three: reproduced; none: not reproduced; else "
            "partly (as docs/results/endogenous.md judges E1).")
    return _finish("E1", n, parts, nums, rule, _PROTOCOL)


# --- E2 ----------------------------------------------------------------------------------------
def e2(pool: Mapping[str, pl.DataFrame]) -> Verdict:
    """|Ĉ(t, ω_AF)| rises into the slip selectively, peaks at it, decays after; small off ω_AF."""
    chat = _xyz_raw(pool["chat_pooled"])
    n = _fewest(chat)
    af = chat.filter(pl.col("label") == AF_LABEL)
    before = af.filter(pl.col("phase") == "before")
    far, near = before.filter(pl.col("offset") > FAR), before.filter(pl.col("offset") <= FAR)

    def mean_of(df: pl.DataFrame, col: str) -> tuple[float, float]:  # mean of pooled means, its s.e.
        se = df[f"{col}_se"].fill_null(float("nan")).to_numpy()
        return float(df[f"{col}_mean"].to_numpy().mean()), float(math.sqrt(float((se ** 2).sum())) / df.height)

    far_c, far_c_se = mean_of(far, "C_hat")
    far_s, far_s_se = mean_of(far, "selectivity")
    top = near.sort("C_hat_mean", descending=True).row(0, named=True)
    top_s = near.sort("selectivity_mean", descending=True).row(0, named=True)
    peak = before.sort("C_hat_mean", descending=True).row(0, named=True)
    aft_c, aft_c_se = mean_of(af.filter(pl.col("phase") == "after"), "C_hat")
    closest = before.sort("offset").row(0, named=True)
    rises = (top["C_hat_mean"] - far_c > SIGMAS * math.hypot(_se(top, "C_hat"), far_c_se)
             and top_s["selectivity_mean"] - far_s > SIGMAS * math.hypot(_se(top_s, "selectivity"), far_s_se))
    peaks = (peak["offset"] <= AT_SLIP
             and peak["C_hat_mean"] - aft_c > SIGMAS * math.hypot(_se(peak, "C_hat"), aft_c_se))
    off = chat.filter(pl.col("label").is_in(OFF_LABELS)).with_columns(
        (pl.col("selectivity_mean") - SIGMAS * pl.col("selectivity_se").fill_null(float("nan"))).alias("lo"))
    off_top = off.sort("lo", descending=True, nulls_last=True).row(0, named=True)
    parts = {"|Ĉ(ω_AF)| rises towards the slip, more than the spectrum (selectivity)": bool(rises),
             "it peaks at the slip (lead ≤ 3) and decays after": bool(peaks),
             "off ω_AF, Ĉ stays small and noisy": not off_top["lo"] > LINE_SELECTIVITY}
    nums = [Number("|Ĉ(ω_AF)| far (mean over leads > 20)", far_c, far_c_se, "", n),
            Number(f"|Ĉ(ω_AF)| largest before the slip (lead {peak['offset']:g})", peak["C_hat_mean"],
                   _se(peak, "C_hat"), "", n),
            Number(f"|Ĉ(ω_AF)| closest to the slip (lead {closest['offset']:g})", closest["C_hat_mean"],
                   _se(closest, "C_hat"), "", n),
            Number("|Ĉ(ω_AF)| after the slip (mean over delays)", aft_c, aft_c_se, "", n),
            Number("selectivity at ω_AF far (mean over leads > 20)", far_s, far_s_se, "", n),
            Number(f"selectivity at ω_AF largest near (lead {top_s['offset']:g})", top_s["selectivity_mean"],
                   _se(top_s, "selectivity"), "", n),
            Number(f"largest selectivity off ω_AF ({off_top['label']}, {off_top['phase']} "
                   f"{off_top['offset']:g})", off_top["selectivity_mean"], _se(off_top, "selectivity"), "", n)]
    rule = ("Rule: at the measured ω_AF, (1) the largest |Ĉ| and the largest selectivity (|Ĉ| over the median of "
            "its spectrum in 0.3π–4π) at leads ≤ 20 exceed their means over the far leads (> 20) by "
            f"{SIGMAS:g} standard errors: the ω_AF line, not only the whole spectrum, grows; (2) the largest |Ĉ| "
            f"before the slip is at a lead ≤ {AT_SLIP:g} and exceeds the mean after the slip by {SIGMAS:g} s.e.; "
            f"(3) no frequency off ω_AF (0.5π, 0.6π, 2π, 3π) has a selectivity above {LINE_SELECTIVITY:g} at "
            f"{SIGMAS:g} s.e. in any phase. All three: reproduced; none: not reproduced; else partly. A rise that "
            "every frequency shares, and a decay after a peak that is not at the slip, do not count "
            "(docs/results/endogenous.md: not reproduced for a broadband rise peaking at leads 12–14).")
    return _finish("E2", n, parts, nums, rule, _PROTOCOL)


# --- E3 ----------------------------------------------------------------------------------------
def e3(pool: Mapping[str, pl.DataFrame], driven: Mapping[str, pl.DataFrame] | None = None) -> Verdict:
    """Fewer than 10 % rattlers, by both criteria of :mod:`granfault.endogenous.rattlers`."""
    r = pool["rattlers_pooled"].row(0, named=True)
    n = int(r["n_slips"])
    crit = {"the adopted criterion (held by ≥ 3 force-bearing contacts in < half the snapshots)":
            "fraction_held_mean", "a mean touching-contact count < 4": "fraction_contacts_mean"}
    parts = {f"< 10 % by {k}": float(r[f"{c}_mean"]) + SIGMAS * _se(r, c) < RATTLER_MAX for k, c in crit.items()}
    nums = [_num(f"rattlers, {k}", r, c, "%", 100) for k, c in crit.items()]
    if driven is not None and "rattlers_pooled" in driven:
        d = driven["rattlers_pooled"].row(0, named=True)
        nums += [_num(f"rattlers, driven run, {k}", d, c, "%", 100) for k, c in crit.items()]
    rule = (f"Rule: a criterion gives fewer than {RATTLER_MAX:.0%} rattlers when the mean over slips (each slip: "
            f"the mean over its unperturbed V = 0 replicas before the slip) plus {SIGMAS:g} standard errors is "
            "below 10 %. Both criteria: reproduced; neither: not reproduced; one: partly (the review names no "
            "criterion; docs/results/endogenous.md reports both). The driven run's fractions are shown, not judged.")
    return _finish("E3", n, parts, nums, rule, _PROTOCOL)


# --- E4 ----------------------------------------------------------------------------------------
def e4(pool: Mapping[str, pl.DataFrame], omega_af: float = OMEGA_AF) -> Verdict:
    """Backbone orbits far from slips: along x, planar and elliptic, at ω_AF, z weaker."""
    orb = pool["orbits_pooled"]
    lead = float(orb["lead"].to_numpy().max())
    r = _one(orb, "orbits", lead=lead)
    n = int(r["n_slips"])
    lo = lambda c: float(r[f"{c}_mean"]) - SIGMAS * _se(r, c)  # noqa: E731
    hi = lambda c: float(r[f"{c}_mean"]) + SIGMAS * _se(r, c)  # noqa: E731
    parts = {"orbits along x": lo("major_within_30_of_x") > ALONG_X_MIN,
             "planar and elliptic": hi("planarity") < PLANARITY_MAX and lo("flatness") > hi("planarity"),
             "the x motion at ω_AF": lo("omega_x_near_af") > AF_GRAINS_MIN,
             "z weaker than x at ω_AF": hi("af_z_over_x") < 1.0}
    nums = [_num("major axes within 30° of x (isotropic 0.134)", r, "major_within_30_of_x"),
            _num("planarity sqrt(λ3/λ1)", r, "planarity"), _num("ellipticity (flatness) sqrt(λ2/λ1)", r, "flatness"),
            _num("dominant ω of the x motion", r, "omega_x", "π", 1 / math.pi),
            _num("grains whose x motion is within 15 % of ω_AF", r, "omega_x_near_af"),
            _num("z/x amplitude at ω_AF (1.0–1.5π)", r, "af_z_over_x")]
    rule = (f"Rule: far from the slip (the largest lead with positions, {lead:g}), over the backbone of each slip "
            f"(medians, then mean ± s.e. over slips), at {SIGMAS:g} standard errors: most major axes within 30° of x "
            f"(fraction > {ALONG_X_MIN:g}); planar (planarity < {PLANARITY_MAX:g}) and elliptic (flatness above the "
            f"planarity); at ω_AF = {omega_af / math.pi:.2f}π (the fraction of grains whose dominant x frequency is "
            f"within 15 % of ω_AF > {AF_GRAINS_MIN:g}); z weaker than x at ω_AF (the median z/x amplitude in "
            "1.0–1.5π below 1). All four: reproduced; none: not reproduced; else partly. \"Rattlers move straight "
            "between collisions\" is not measured over grains (the trajectories figure shows one rattler).")
    return _finish("E4", n, parts, nums, rule, _PROTOCOL)


# --- E5, E6 ------------------------------------------------------------------------------------
def _fractions(table: pl.DataFrame, perturbation: str, lead: float) -> dict[str, Any]:
    return _one(table, "angle fractions", perturbation=perturbation, phase="before", offset=lead, reference="raw",
                grains="backbone")


def e5(pool: Mapping[str, pl.DataFrame], driven: Mapping[str, pl.DataFrame] | None = None) -> Verdict:
    """P(θ) sharply peaked at 90° at lead 20, spreading towards small θ at lead 5."""
    t = pool["angle_fractions_pooled"]
    far, near = _fractions(t, "none", LEAD_FAR), _fractions(t, "none", LEAD_NEAR)
    n = int(min(far["n_slips"], near["n_slips"]))
    spread, spread_se = _diff(near, far, "below_45")
    parts = {"sharply peaked at 90° far from the slip": float(far["near_90_mean"]) - SIGMAS * _se(far, "near_90")
             > PEAK_FACTOR * ISOTROPIC_NEAR_90,
             "spreads towards small θ close to it": spread > SIGMAS * spread_se}
    nums = [_num(f"weight in 80–100°, lead {LEAD_FAR:g} (isotropic 0.174)", far, "near_90"),
            _num(f"weight in 80–100°, lead {LEAD_NEAR:g}", near, "near_90"),
            _num(f"weight θ < 45°, lead {LEAD_FAR:g} (isotropic 0.146)", far, "below_45"),
            _num(f"weight θ < 45°, lead {LEAD_NEAR:g}", near, "below_45"),
            Number(f"θ < 45°: lead {LEAD_NEAR:g} − lead {LEAD_FAR:g}", spread, spread_se, "", n)]
    if driven is not None and "angle_fractions_pooled" in driven:
        for lead in (LEAD_FAR, LEAD_NEAR):
            d = _fractions(driven["angle_fractions_pooled"], "none", lead)
            nums += [_num(f"driven run: weight in 80–100°, lead {lead:g}", d, "near_90"),
                     _num(f"driven run: weight θ < 45°, lead {lead:g}", d, "below_45")]
    rule = (f"Rule: θ of the backbone's raw velocities against z, pooled over [t, t + 10], V = 0 replicas. Sharply "
            f"peaked at 90°: the weight in 80–100° at lead {LEAD_FAR:g} exceeds {PEAK_FACTOR:g} × the isotropic "
            f"0.174 at {SIGMAS:g} standard errors. Spreading towards small θ: the weight below 45° at lead "
            f"{LEAD_NEAR:g} exceeds that at lead {LEAD_FAR:g} by {SIGMAS:g} s.e. of the difference. Both: reproduced; "
            "neither: not reproduced; one: partly. The driven run (the other reading of \"unperturbed evolution\") "
            "is shown, not judged.")
    return _finish("E5", n, parts, nums, rule, _PROTOCOL)


def e6(pool: Mapping[str, pl.DataFrame]) -> Verdict:
    """Under P+ at ω_AF: weight near θ = 0, and P(θ) the same at leads 20 and 5."""
    t = pool["angle_fractions_pooled"]
    rows = {(k, lead): _fractions(t, k, lead) for k in ("none", "P+") for lead in (LEAD_FAR, LEAD_NEAR)}
    n = int(min(r["n_slips"] for r in rows.values()))
    gains = {lead: _diff(rows["P+", lead], rows["none", lead], "below_45") for lead in (LEAD_FAR, LEAD_NEAR)}
    drift = {c: _diff(rows["P+", LEAD_FAR], rows["P+", LEAD_NEAR], c) for c in ("below_45", "near_90")}
    parts = {"weight near θ = 0 under P+": all(g > SIGMAS * s for g, s in gains.values()),
             "time independent (leads 20 and 5 alike)": all(abs(d) < SIGMAS * s for d, s in drift.values())}
    nums = [_num(f"P+: weight θ < 45°, lead {lead:g}", rows["P+", lead], "below_45") for lead in (LEAD_FAR, LEAD_NEAR)]
    nums += [Number(f"P+ − unperturbed, θ < 45°, lead {lead:g}", g, s, "", n) for lead, (g, s) in gains.items()]
    nums += [Number(f"P+: lead {LEAD_FAR:g} − lead {LEAD_NEAR:g}, {c}", d, s, "", n) for c, (d, s) in drift.items()]
    rule = (f"Rule: P+ (α = 0.05, τ = 10) at the measured ω_AF from the branch time, θ of the backbone's raw "
            f"velocities pooled over the 10 time units it acts. Weight near θ = 0: the weight below 45° under P+ "
            f"exceeds the unperturbed one by {SIGMAS:g} standard errors at both leads. Time independent: the weights "
            f"below 45° and in 80–100° under P+ differ between leads {LEAD_FAR:g} and {LEAD_NEAR:g} by less than "
            f"{SIGMAS:g} s.e. Both: reproduced; neither: not reproduced; one: partly.")
    return _finish("E6", n, parts, nums, rule, _PROTOCOL)


# --- figures -----------------------------------------------------------------------------------
def _slip_dirs(ctx: Context) -> list[Path]:
    return [ctx.path(t.name) for t in tasks(ctx.level) if t.name != "endogenous/pool"]


def _meta(ctx: Context) -> dict[str, Any]:
    """The figures' metadata: the slips (seed run, rank, index, t_s, size) and the pool's inputs."""
    pool = ctx.path("endogenous/pool")
    meta: dict[str, Any] = {"slips": pl.read_csv(pool / "slips.csv").to_dicts(), "omega_af": OMEGA_AF}
    if (pool / "pool" / "pool.json").is_file():
        meta["pool"] = json.loads((pool / "pool" / "pool.json").read_text())["sources"]
    return meta


def _fig_chat(ctx: Context, chat: pl.DataFrame, meta: dict[str, Any]) -> FigureRef:
    """|Ĉ| and the selectivity against time from the slip, at ω_AF and off it (mean ± s.e.)."""
    from granfault.figures import figure_or_new

    d = _xyz_raw(chat).filter(pl.col("label").is_in([AF_LABEL, "ω = 0.6π", "ω = 2π"])).with_columns(
        pl.when(pl.col("phase") == "before").then(-pl.col("offset")).otherwise(pl.col("offset")).alias("x"))
    fig = figure_or_new(size=(10, 3.8))
    axes = fig.subplots(1, 2)
    for label, colour in zip(d["label"].unique(maintain_order=True).to_list(), ("tab:red", "tab:blue", "tab:green")):
        for phase, ls in (("before", "o-"), ("after", "s--")):
            p = d.filter((pl.col("label") == label) & (pl.col("phase") == phase)).sort("x")
            for ax, col in zip(axes, ("C_hat", "selectivity")):
                ax.errorbar(p["x"], p[f"{col}_mean"], yerr=p[f"{col}_se"].fill_null(0.0), fmt=ls, ms=3, capsize=2,
                            color=colour, label=f"{label} ({phase})")
    for ax, name in zip(axes, ("|Ĉ(t, ω)|", "selectivity |Ĉ| / median")):
        ax.set_yscale("log")
        ax.set_xlabel("t − t_s (before, < 0) or t − t_e (after)")
        ax.set_ylabel(name)
    axes[1].axhline(LINE_SELECTIVITY, color="k", ls=":", lw=0.8)
    axes[0].legend(fontsize=6)
    return ctx.figure(fig, "e2_chat", d.drop("x"), "|Ĉ(t, ω)| of the review's C (xyz, raw) and its selectivity at "
                      "the measured ω_AF, the shear line 0.6π and 2π, before the slip (t − t_s) and after its end "
                      "(t − t_e); mean ± s.e. over slips (Fig. 10).", meta)


def _fig_rattlers(ctx: Context, per: pl.DataFrame, meta: dict[str, Any]) -> FigureRef:
    from granfault.figures import figure_or_new

    fig = figure_or_new(size=(6.4, 3.6))
    ax = fig.subplots()
    x = list(range(per.height))
    ax.plot(x, 100 * per["fraction_held_mean"], "o", label="adopted: held by ≥ 3 force-bearing contacts")
    ax.plot(x, 100 * per["fraction_contacts_mean"], "s", label="mean touching-contact count < 4")
    ax.axhline(100 * RATTLER_MAX, color="k", ls=":", label="review: < 10 %")
    ax.set_xticks(x, per["source"].to_list(), rotation=30, ha="right", fontsize=7)
    ax.set_ylim(bottom=0)
    ax.set_ylabel("rattlers [%]")
    fig.subplots_adjust(bottom=0.25)
    ax.legend(fontsize=7)
    return ctx.figure(fig, "e3_rattlers", per, "Rattler fraction of each slip (mean over its unperturbed V = 0 "
                      "replicas before the slip) by the two criteria (Fig. 11).", meta)


def _fig_slip(ctx: Context, name: str, table: str, meta: dict[str, Any], caption: str) -> FigureRef:
    """A figure of the first slip's ``table`` (``correlation`` or ``trajectories``)."""
    from granfault.endogenous import plots
    from granfault.tables import read_parquet

    df, run_meta = read_parquet(_slip_dirs(ctx)[0] / "v0" / f"{table}.parquet")
    if table == "correlation":
        df = df.filter((pl.col("component") == "xyz") & (pl.col("reference") == "raw"))
        fig = plots.plot_correlation(df)
    else:
        fig = plots.plot_trajectories(df)
    keep = {k: run_meta.get(k) for k in ("run", "seed", "slip", "leads", "after", "window", "omega_p")}
    return ctx.figure(fig, name, df, caption, {**meta, "source": keep})


def _fig_angles(ctx: Context, meta: dict[str, Any]) -> FigureRef:
    from granfault.endogenous import plots
    from granfault.tables import read_parquet

    parts = []
    for d in _slip_dirs(ctx):
        df, m = read_parquet(d / "v0" / "angles.parquet")
        parts.append(df.with_columns(pl.lit(f"seed{m['seed']}-slip{m['slip']['slip']}").alias("source")))
    angles = pl.concat(parts).filter((pl.col("grains") == "backbone") & (pl.col("reference") == "raw"))
    return ctx.figure(plots.plot_angles(angles), "e5_e6_angles", angles,
                      "P(θ) of the backbone's raw velocities against z, unperturbed V = 0 (left) and under P+ at the "
                      "measured ω_AF (right), leads 20 and 5; mean ± s.e. over slips (Fig. 12).", meta)


def verdicts(ctx: Context) -> list[Verdict]:
    root = ctx.path("endogenous/pool")
    pool = read_pool(root / "pool")
    driven = read_pool(root / "driven") if (root / "driven").is_dir() else None
    meta = _meta(ctx)
    angles = _fig_angles(ctx, meta)
    s0 = meta["slips"][0]
    first = f"{s0['run']}, slip {s0['slip']}, t_s = {s0['t_s']:.1f}"
    out = [replace(e1(pool), figures=(_fig_slip(ctx, "e1_correlation", "correlation", meta,
                                                f"C(t, t') of the review (xyz, raw) far before (a–c), just before "
                                                f"(d–f) and after (g–i) one slip ({first}) (Fig. 10 a–i)."),)),
           replace(e2(pool), figures=(_fig_chat(ctx, pool["chat_pooled"], meta),)),
           replace(e3(pool, driven), figures=(_fig_rattlers(ctx, pool["rattlers_per_slip"], meta),)),
           replace(e4(pool), figures=(_fig_slip(ctx, "e4_trajectories", "trajectories", meta,
                                                f"High-passed x, y, z displacements of four neighbouring backbone "
                                                f"grains and the nearest rattler (dashed), and their orbits "
                                                f"superposed at a common centre ({first}) (Fig. 11)."),)),
           replace(e5(pool, driven), figures=(angles,)),
           replace(e6(pool), figures=(angles,))]
    return [replace(v, details=(v.details[0], _protocol(ctx.level))) for v in out]


STUDY = Study("endogenous", "Endogenous oscillations: C(t, t'), Ĉ(t, ω), rattlers, orbits, P(θ) (§4c(ii), §4d)",
              CLAIMS, tasks, verdicts)
