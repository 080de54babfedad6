"""Single-block models A, B, C under vertical vibration (review §3a, Fig. 3): claims B1–B3.

Tasks. Each task is one ``granfault block ...`` command of docs/results/block.md (the models
are deterministic ODEs: no seeds, the resolution is the grid). Defaults: k_n = 1000,
γ_n = 10 (e = 0.605), V_d = 0.02, t_tr = 100, t_a = 400, dt ≤ 2e-3 sqrt(1000 m/k_n).

=========  ==============================================================================
level      what runs
=========  ==============================================================================
quick      phase diagrams of A and C on a 13 × 13 grid (f 0.05–50, A 1e-5–10: grid
           ratios 1.78 in f, 3.16 in A); φ(V_d) of B and A at 9 V_d, unvibrated and two
           vibrations (2:0.05, 20:0.01)
standard   the page: 25 × 25 diagrams of A, B, C (k_n = 1e3), A at k_n = 1e4, A and C at
           1e5 (scaled grids), the dt check of A at 1e5, C with the plate's tangential
           motion (``friction``, ``friction+drag``; ``friction`` at 1e5), φ(f/f0) of A at
           3 k_n × 3 amplitudes, φ(V_d) of B and A at 25 V_d × 5 vibrations
full       as standard (deterministic models: more seeds add nothing)
=========  ==============================================================================

The page's accuracy table and single trajectories check the integrator; they judge no claim
and are not run here.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import polars as pl

from granfault.reproduce.plan import Context, Number, Study, Task, Verdict

__all__ = ["STUDY", "column_status", "tasks", "verdicts"]

CLAIMS = ("B1", "B2", "B3")

#: B1: points within this relative distance of the detachment line A = g/(2πf)² are not judged
#: (a choice: lift-off was tested at ±5 % of the line, docs/results/block.md; a grid point at
#: 0.99 A_c may go either way).
LINE_TOL = 0.05
#: B1: fewest low-f grid columns that must follow the line for "partly" (a choice: three
#: frequencies, i.e. more than a factor 3 in f on the coarsest grid).
MIN_FOLLOW = 3
#: B2: "hardly depends on the vibration" allows φ = ⟨(ẋ' − V_d)²⟩/V_d² to move by at most this
#: factor at any V_d (a choice: φ spans 6 decades over V_d, a factor 2 is a small change of it).
PHI_HARDLY = 2.0
#: B3: share of grid points where C must have A's phase for "the same first transition" (a
#: choice: the boundary cells of a 25 × 25 grid are ~5 % of it).
AGREE_MIN = 0.95
#: B3: fewest stick-phase points above the line that C must have and A lack to count as C's own
#: re-entrance (a choice: more than one boundary cell wobbling between two neighbours).
MIN_EXTRA = 3

_Q = ["--nf", "13", "--na", "13"]
_VIB_QUICK = ["--nv", "9", "--vib", "2:0.05", "--vib", "20:0.01"]
_VIB_PAGE = ["--vib", "0.5:0.5", "--vib", "2:0.05", "--vib", "5:0.001", "--vib", "20:0.01"]
_KN1E4 = ["--kn", "1e4", "--f-min", "0.158113883", "--f-max", "158.113883", "--a-min", "1e-6", "--a-max", "1"]
_KN1E5 = ["--kn", "1e5", "--f-min", "0.5", "--f-max", "500", "--a-min", "1e-7", "--a-max", "0.1"]

#: Per level: task (under ``block/``) -> (command, arguments, output table, cost in CPU s from the
#: page's wall times on one thread).
SPECS: dict[str, dict[str, tuple[str, list[str], str, float]]] = {
    "quick": {
        "phase-A": ("phase-diagram", ["--model", "A", *_Q], "phase_A", 10.0),
        "phase-C": ("phase-diagram", ["--model", "C", *_Q], "phase_C", 18.0),
        "vscan-B": ("velocity-scan", ["--model", "B", *_VIB_QUICK], "vscan_B", 12.0),
        "vscan-A": ("velocity-scan", ["--model", "A", *_VIB_QUICK], "vscan_A", 6.0),
    },
    "standard": {
        "phase-A": ("phase-diagram", ["--model", "A"], "phase_A", 40.0),
        "phase-B": ("phase-diagram", ["--model", "B"], "phase_B", 40.0),
        "phase-C": ("phase-diagram", ["--model", "C"], "phase_C", 46.0),
        "phase-A-kn1e4": ("phase-diagram", ["--model", "A", *_KN1E4, "--tag", "kn1e4"], "phase_A_kn1e4", 132.0),
        "phase-A-kn1e5": ("phase-diagram", ["--model", "A", *_KN1E5, "--tag", "kn1e5"], "phase_A_kn1e5", 418.0),
        "phase-C-kn1e5": ("phase-diagram", ["--model", "C", *_KN1E5, "--tag", "kn1e5"], "phase_C_kn1e5", 787.0),
        "phase-A-kn1e5-dt-half": ("phase-diagram", ["--model", "A", "--kn", "1e5", "--f-min", "5", "--f-max", "500",
                                                    "--nf", "9", "--a-min", "1e-6", "--a-max", "1e-4", "--na", "3",
                                                    "--dt-max", "1e-4", "--steps-per-period", "80",
                                                    "--tag", "kn1e5_dt_half"], "phase_A_kn1e5_dt_half", 46.0),
        "phase-C-friction": ("phase-diagram", ["--model", "C", "--plate-tangential", "friction", "--tag", "friction"],
                             "phase_C_friction", 91.0),
        "phase-C-friction-drag": ("phase-diagram", ["--model", "C", "--plate-tangential", "friction+drag",
                                                    "--tag", "friction_drag"], "phase_C_friction_drag", 84.0),
        "phase-C-friction-kn1e5": ("phase-diagram", ["--model", "C", *_KN1E5, "--plate-tangential", "friction",
                                                     "--tag", "friction_kn1e5"], "phase_C_friction_kn1e5", 808.0),
        "stiffness-A": ("stiffness-scan", ["--model", "A", "--stiffness", "1e3", "--stiffness", "1e4", "--stiffness",
                                           "1e5", "--amp-scaled", "0.03", "--amp-scaled", "0.1", "--amp-scaled", "0.3"],
                        "stiffness_A", 144.0),
        "vscan-B": ("velocity-scan", ["--model", "B", *_VIB_PAGE], "vscan_B", 49.0),
        "vscan-A": ("velocity-scan", ["--model", "A", *_VIB_PAGE], "vscan_A", 24.0),
    },
}
SPECS["full"] = SPECS["standard"]

#: The A diagrams of B1, per k_n, and the (C, A) pairs of B3 with the reading they test.
_A_DIAGRAMS = (("phase-A", 1e3), ("phase-A-kn1e4", 1e4), ("phase-A-kn1e5", 1e5))
_C_PAIRS = (("phase-C", "phase-A", "printed Eqs. 3.6–3.7, k_n = 1e3"),
            ("phase-C-kn1e5", "phase-A-kn1e5", "printed Eqs. 3.6–3.7, k_n = 1e5"),
            ("phase-C-friction", "phase-A", "plate tangential motion `friction`, k_n = 1e3"),
            ("phase-C-friction-drag", "phase-A", "plate tangential motion `friction+drag`, k_n = 1e3"),
            ("phase-C-friction-kn1e5", "phase-A-kn1e5", "plate tangential motion `friction`, k_n = 1e5"))


def tasks(level: str) -> list[Task]:
    """The tasks of ``level`` (see the module docstring): each is ``granfault block ACTION ARGS``
    (:func:`granfault.reproduce.tasks.study_command`; only ``phase-diagram`` has a progress line to
    silence), writing its Parquet table and PNG."""
    return [Task(f"block/{name}", "granfault.reproduce.tasks:study_command",
                 {"words": ["block", action], "args": args, "quiet": action == "phase-diagram"}, cost=cost)
            for name, (action, args, _file, cost) in SPECS[level].items()]


def _table(ctx: Context, name: str) -> tuple[pl.DataFrame, dict[str, Any]] | None:
    """The table of task ``block/<name>`` and its metadata, None if the level has no such task."""
    from granfault.tables import read_parquet

    spec = SPECS[ctx.level].get(name)
    if spec is None or f"block/{name}" not in ctx.outputs:
        return None
    return read_parquet(ctx.path(f"block/{name}") / f"{spec[2]}.parquet")


def _f0(meta: dict[str, Any]) -> float:
    """The contact frequency sqrt(k_n/m)/2π of a table's parameters."""
    from granfault.block.params import BlockParams

    return BlockParams(**meta["params"]).contact_frequency


# --- B1 -----------------------------------------------------------------------------------------------
def column_status(amp: np.ndarray, a_detach: float, stick_slip: np.ndarray) -> str:
    """One frequency's column against the detachment line: ``untested`` (no grid point on one
    side beyond LINE_TOL), ``slides below`` (a point at A ≤ (1 − LINE_TOL) A_c slides),
    ``stick-slip above`` (a point at A ≥ (1 + LINE_TOL) A_c stick-slips) or ``follows``."""
    below = amp <= (1 - LINE_TOL) * a_detach
    above = amp >= (1 + LINE_TOL) * a_detach
    if not below.any() or not above.any():
        return "untested"
    if (~stick_slip[below]).any():
        return "slides below"
    if stick_slip[above].any():
        return "stick-slip above"
    return "follows"


def line_columns(table: pl.DataFrame) -> pl.DataFrame:
    """Per grid frequency of a phase diagram: its :func:`column_status`."""
    rows = []
    for (f,), g in table.sort("freq", "amp").group_by(["freq"], maintain_order=True):
        rows.append({"freq": f, "status": column_status(g["amp"].to_numpy(), float(g["a_detach"][0]),
                                                        (g["phase"] == "stick-slip").to_numpy())})
    return pl.DataFrame(rows)


def line_hold(columns: pl.DataFrame) -> dict[str, Any]:
    """How far up in f the line holds: the tested columns that follow it from the lowest f on
    (``n_follow`` of ``n_tested``), the highest of them (``f_hold``) and the first that fails."""
    tested = columns.filter(pl.col("status") != "untested").sort("freq")
    status = tested["status"].to_list()
    n = next((i for i, s in enumerate(status) if s != "follows"), len(status))
    return {"n_follow": n, "n_tested": len(status), "f_hold": float(tested["freq"][n - 1]) if n else float("nan"),
            "f_fail": float(tested["freq"][n]) if n < len(status) else float("nan"),
            "fail": status[n] if n < len(status) else "", "all_follow": n == len(status) and n > 0}


def b1_rule(holds: Sequence[dict[str, Any]]) -> str:
    """Reproduced if every tested column of every A diagram follows the line, partly if each
    follows it over at least MIN_FOLLOW columns from the lowest f, not reproduced otherwise."""
    if holds and all(h["all_follow"] for h in holds):
        return "reproduced"
    if holds and all(h["n_follow"] >= MIN_FOLLOW for h in holds):
        return "partly"
    return "not reproduced"


def _b1(ctx: Context) -> Verdict:
    from granfault.block.phase import REENTRY_MARGIN, compare_phases, reentrance_frequency
    from granfault.block.plots import plot_phase_diagram
    from granfault.block.scan import stick_slip_above_line

    holds, numbers, lines, figs, grids = [], [], [], [], []
    for name, kn in _A_DIAGRAMS:
        got = _table(ctx, name)
        if got is None:
            continue
        table, meta = got
        f0 = _f0(meta)
        h = line_hold(line_columns(table))
        holds.append(h)
        freqs = table["freq"].to_numpy()
        grids.append(f"k_n = {kn:g}: {meta['n_freqs']} f × {meta['n_amps']} A, f = {freqs.min():.3g}–{freqs.max():.3g}")
        f_re = reentrance_frequency(table)
        numbers += [Number(f"columns following the line from the lowest f (k_n = {kn:g})", h["n_follow"], None, "",
                           h["n_tested"]),
                    Number(f"highest f where it holds (k_n = {kn:g})", h["f_hold"], None, "1/time"),
                    Number(f"that f / f0 (k_n = {kn:g})", h["f_hold"] / f0, None, "")]
        if f_re is not None:
            numbers.append(Number(f"lowest f with stick-slip at A ≥ {REENTRY_MARGIN:g} A_c, / f0 (k_n = {kn:g})",
                                  f_re / f0, None, ""))
        fail = f"; first failure at f = {h['f_fail']:.3g} ({h['fail']})" if h["fail"] else ""
        lines.append(f"k_n = {kn:g}: holds for {h['n_follow']}/{h['n_tested']} columns up to f = {h['f_hold']:.3g} "
                     f"(f/f0 = {h['f_hold'] / f0:.2g}){fail}; stick-slip at ≥ {REENTRY_MARGIN:g} A_c from "
                     + ("nowhere" if f_re is None else f"f = {f_re:.3g} (f/f0 = {f_re / f0:.2g})"))
        fig = plot_phase_diagram(table, title=f"model A, k_n = {kn:g}: log10 φ")
        figs.append(ctx.figure(fig, f"b1_phase_A_kn{kn:g}", table, f"model A, k_n = {kn:g}: φ(f, A), the "
                               "detachment line red (review Fig. 3 left)", {"source": meta}))
    if not holds:
        return Verdict("B1", "not attempted", "no phase diagram of model A at this level")
    extra = []
    dt = _table(ctx, "phase-A-kn1e5-dt-half")
    ref = _table(ctx, "phase-A-kn1e5")
    if dt is not None and ref is not None:
        cmp = compare_phases(dt[0], ref[0])
        kept = int((~cmp["differs"]).sum())
        numbers.append(Number("dt check (k_n = 1e5, dt_max / 2): points keeping their phase", kept, None, "",
                              cmp.height))
        extra.append(f"The dt check keeps the phase at {kept}/{cmp.height} points.")
    st = _table(ctx, "stiffness-A")
    if st is not None:
        for r in stick_slip_above_line(st[0]).iter_rows(named=True):
            span = "none" if r["r_min"] is None else f"f/f0 = {r['r_min']:.3g}–{r['r_max']:.3g}"
            extra.append(f"φ(f/f0) at A = {r['amp_scaled']:g} m g/k_n, k_n = {r['k_n']:g}: "
                         f"{r['n_stick_slip']}/{r['n_above']} points above the line stick-slip ({span}).")
    verdict = b1_rule(holds)
    details = (
        f"Protocol: model A phase diagrams ({'; '.join(grids)}), φ ≥ 1 is stick-slip. " + "; ".join(lines) + ". "
        + " ".join(extra),
        f"Rule: a grid column (one f) follows the line when every point at A ≤ {1 - LINE_TOL:g} A_c stick-slips and "
        f"every point at A ≥ {1 + LINE_TOL:g} A_c slides (A_c = g/(2πf)²; columns without points on both sides are "
        f"not tested). Reproduced if every tested column of every k_n follows it; partly if each k_n's diagram "
        f"follows it over at least {MIN_FOLLOW} columns from its lowest f and fails above (where it fails is "
        "quoted in f/f0, f0 = sqrt(k_n/m)/2π); not reproduced otherwise.",
    )
    return Verdict("B1", verdict, "; ".join(lines), tuple(numbers), details, tuple(figs))


# --- B2 -----------------------------------------------------------------------------------------------
def phase_changes(table: pl.DataFrame) -> dict[str, Any]:
    """Against the unvibrated curve (amp = 0) of a velocity scan: per vibrated curve, how many V_d
    have another phase (``n_diff``), the largest |Δ log10 φ| (``dlog``), and whether the
    unvibrated curve has both phases (``crosses``)."""
    base = table.filter(pl.col("amp") == 0).sort("v_d")
    out: dict[str, Any] = {"crosses": base["phase"].n_unique() == 2, "n_v": base.height, "curves": []}
    for (f, a), g in table.filter(pl.col("amp") > 0).group_by(["freq", "amp"], maintain_order=True):
        j = base.join(g.sort("v_d"), on="v_d", suffix="_vib")
        dlog = np.abs(np.log10(np.maximum(j["phi_vib"].to_numpy(), 1e-12) / np.maximum(j["phi"].to_numpy(), 1e-12)))
        out["curves"].append({"freq": f, "amp": a, "accel": float(g["accel"][0]),
                              "n_diff": int((j["phase"] != j["phase_vib"]).sum()), "dlog": float(dlog.max())})
    return out


def b2_rule(changes: dict[str, Any]) -> str:
    """Reproduced if the unvibrated φ(V_d) crosses φ = 1 and every vibration keeps the phase at
    every V_d and moves φ by at most :data:`PHI_HARDLY`; partly if the phases are kept but φ
    moves more, or if each vibration changes the phase at one V_d at most (the crossing moved by
    one grid step); not reproduced otherwise (or without a V_d crossing)."""
    if not changes["crosses"] or not changes["curves"]:
        return "not reproduced"
    worst = max(c["n_diff"] for c in changes["curves"])
    moved = max(c["dlog"] for c in changes["curves"]) > np.log10(PHI_HARDLY)
    if worst == 0:
        return "partly" if moved else "reproduced"
    return "partly" if worst <= 1 else "not reproduced"


def _crossing(table: pl.DataFrame) -> tuple[float, float]:
    """The last stick-slip V_d and the first sliding one above it on the unvibrated curve."""
    base = table.filter(pl.col("amp") == 0).sort("v_d")
    ss = base.filter(pl.col("phase") == "stick-slip")["v_d"]
    if ss.len() == 0:
        return float("nan"), float("nan")
    above = base.filter(pl.col("v_d") > ss.to_numpy().max())["v_d"]
    last = float(ss.to_numpy().max())
    return last, float(above.to_numpy().min()) if above.len() else float("nan")


def _b2(ctx: Context) -> Verdict:
    from granfault.block.params import BlockParams
    from granfault.block.plots import plot_velocity_scan

    got = _table(ctx, "vscan-B")
    if got is None:
        return Verdict("B2", "not attempted", "no velocity scan of model B at this level")
    table, meta = got
    ch = phase_changes(table)
    verdict = b2_rule(ch)
    lo, hi = _crossing(table)
    phi0 = table.filter(pl.col("amp") == 0)["phi"].to_numpy()
    numbers = [Number("unvibrated φ: largest / smallest over V_d (decades)",
                      float(np.log10(phi0.max() / max(phi0.min(), 1e-12))), None, "", ch["n_v"]),
               Number("unvibrated crossing of φ = 1: last stick-slip V_d", lo, None, "length/time"),
               Number("unvibrated crossing of φ = 1: first sliding V_d", hi, None, "length/time")]
    for c in ch["curves"]:
        numbers += [Number(f"V_d with another phase, f = {c['freq']:g}, A = {c['amp']:g} ({c['accel']:.3g} g)",
                           c["n_diff"], None, "", ch["n_v"]),
                    Number(f"largest |Δ log10 φ|, f = {c['freq']:g}, A = {c['amp']:g}", c["dlog"], None, "", ch["n_v"])]
    extra = []
    a_scan = _table(ctx, "vscan-A")
    if a_scan is not None:
        vib_a = a_scan[0].filter(pl.col("amp") > 0)
        phi_a = float(vib_a["phi"].to_numpy().max())
        numbers.append(Number("model A under the same vibrations: largest φ", phi_a, None, "", vib_a.height))
        extra.append(f"Model A under the same vibrations: φ ≤ {phi_a:.3g} "
                     f"({int((vib_a['phase'] == 'stick-slip').sum())}/{vib_a.height} stick-slip points).")
    b_phase = _table(ctx, "phase-B")
    if b_phase is not None:
        n_ss = int((b_phase[0]["phase"] == "stick-slip").sum())
        numbers.append(Number("model B phase diagram (V_d = 0.02): stick-slip points", n_ss, None, "",
                              b_phase[0].height))
        extra.append(f"B's (f, A) diagram at V_d = 0.02 stick-slips at {n_ss}/{b_phase[0].height} points.")
    worst = max(c["dlog"] for c in ch["curves"]) if ch["curves"] else float("nan")
    summary = (f"φ = 1 crossed between V_d = {lo:.3g} and {hi:.3g}; the {len(ch['curves'])} vibrations change the "
               f"phase at {sum(c['n_diff'] for c in ch['curves'])} of {len(ch['curves']) * ch['n_v']} points "
               f"(φ itself by up to {10 ** worst:.3g}×)")
    details = (
        f"Protocol: `granfault block velocity-scan` of model B, {ch['n_v']} V_d from 0.002 to 2, windows covering "
        "a drive travel of 10, unvibrated and vibrated (f:A = "
        + ", ".join(f"{c['freq']:g}:{c['amp']:g}" for c in ch["curves"]) + "). " + " ".join(extra),
        "Rule: the phase (φ ≥ 1: stick-slip) of each vibrated curve is compared with the unvibrated one at the same "
        "V_d. Reproduced if the unvibrated curve changes phase with V_d and no vibration changes the phase at any "
        f"V_d and φ moves by at most {PHI_HARDLY:g}× at every V_d ('hardly'); partly if the phases hold but φ moves "
        "more, or a vibration changes the phase at one V_d at most (the crossing moved by one grid step); not "
        "reproduced otherwise.",
    )
    params = BlockParams(**meta["params"])
    fig = plot_velocity_scan(table, v_star=params.v_star, v_bump=float(np.sqrt(params.k_d / params.mass) / params.k_x),
                             title="model B: φ against V_d")
    ref = ctx.figure(fig, "b2_vscan_B", table, "model B: φ against the drive velocity, with and without vibration",
                     {"source": meta})
    return Verdict("B2", verdict, summary, tuple(numbers), details, (ref,))


# --- B3 -----------------------------------------------------------------------------------------------
def c_against_a(c: pl.DataFrame, a: pl.DataFrame) -> dict[str, Any]:
    """C's phase diagram against A's on the same grid: ``extra``, C's stick-phase points above the
    line (φ ≥ 1, stuck ≥ STUCK_MIN, A ≥ REENTRY_MARGIN A_c) where A has none; ``agree``, the share
    of the other points where C has A's phase; and the stick-phase counts of each."""
    from granfault.block.phase import REENTRY_MARGIN, STUCK_MIN, compare_phases

    cmp = compare_phases(c, a)
    above = pl.col("amp") >= REENTRY_MARGIN * pl.col("a_detach")

    def stick(i: int) -> pl.Expr:
        return (pl.col(f"phase_{i}") == "stick-slip") & (pl.col(f"stuck_{i}") >= STUCK_MIN) & above

    extra = cmp.filter(stick(1) & ~stick(2))
    rest = cmp.filter(~(stick(1) & ~stick(2)))
    agree = float((~rest["differs"].to_numpy()).mean()) if rest.height else 0.0
    return {"n": cmp.height, "extra": extra.height, "agree": agree,
            "n_agree": int((~cmp["differs"]).sum()), "stick_c": cmp.filter(stick(1)).height,
            "stick_a": cmp.filter(stick(2)).height,
            "f_extra": float(extra["freq"].to_numpy().min()) if extra.height else float("nan")}


def b3_rule(printed: Sequence[dict[str, Any]], alternative: Sequence[dict[str, Any]]) -> str:
    """Reproduced if a printed-equations diagram of C has A's first transition (AGREE_MIN) and its
    own re-entrance (≥ MIN_EXTRA stick-phase points above the line that A lacks); partly if only
    an alternative reading does, or C has its own re-entrance but not A's first transition; not
    reproduced if no reading gives C a re-entrance of its own."""
    def full(r: dict[str, Any]) -> bool:
        return r["extra"] >= MIN_EXTRA and r["agree"] >= AGREE_MIN

    if any(full(r) for r in printed):
        return "reproduced"
    if any(full(r) for r in alternative) or any(r["extra"] >= MIN_EXTRA for r in (*printed, *alternative)):
        return "partly"
    return "not reproduced"


def _b3(ctx: Context) -> Verdict:
    from granfault.block.plots import plot_phase_diagram

    printed: list[dict[str, Any]] = []
    alternative: list[dict[str, Any]] = []
    numbers, lines, figs = [], [], []
    for c_name, a_name, label in _C_PAIRS:
        c, a = _table(ctx, c_name), _table(ctx, a_name)
        if c is None or a is None:
            continue
        r = c_against_a(c[0], a[0])
        (printed if label.startswith("printed") else alternative).append(r)
        numbers += [Number(f"C with A's phase ({label})", r["n_agree"], None, "", r["n"]),
                    Number(f"stick-phase points above 2 A_c, C / A ({label})", r["stick_c"], None, "", r["stick_a"]),
                    Number(f"C's own stick-phase points above 2 A_c ({label})", r["extra"], None, "", r["n"])]
        lines.append(f"{label}: C has A's phase at {r['n_agree']}/{r['n']} points; stick phases above 2 A_c at "
                     f"{r['stick_c']} (C) and {r['stick_a']} (A) points, {r['extra']} of them C's own")
        if c_name == "phase-C":
            fig = plot_phase_diagram(c[0], title="model C, k_n = 1000: log10 φ")
            figs.append(ctx.figure(fig, "b3_phase_C", c[0], "model C (printed equations): φ(f, A), the detachment "
                                   "line red (review Fig. 3 right)", {"source": c[1]}))
    if not printed and not alternative:
        return Verdict("B3", "not attempted", "no phase diagrams of C and A at this level")
    verdict = b3_rule(printed, alternative)
    details = (
        "Protocol: C's phase diagrams against A's on the same grid (`compare_phases`); "
        + "; ".join(lines) + ".",
        f"Rule: C's own re-entrance is the stick-phase points (φ ≥ 1, stuck ≥ 10 % of t_a) at A ≥ 2 A_c where A has "
        f"none; C has A's first transition when it has A's phase at ≥ {AGREE_MIN:.0%} of the remaining points. "
        f"Reproduced if the printed equations give both (at least {MIN_EXTRA} own points); partly if only an "
        "alternative reading (the plate's tangential motion) does, or C re-enters on its own without A's first "
        "transition; not reproduced if no reading gives C a re-entrance that A lacks.",
    )
    return Verdict("B3", verdict, lines[0] if lines else "", tuple(numbers), details, tuple(figs))


def verdicts(ctx: Context) -> list[Verdict]:
    """B1–B3 from the finished scans (see the module docstring)."""
    return [_b1(ctx), _b2(ctx), _b3(ctx)]


STUDY = Study("block", "Single-block models A, B, C under vibration (§3a)", CLAIMS, tasks, verdicts)
