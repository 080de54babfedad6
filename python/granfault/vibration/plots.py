"""Figures of the vibrated scenes. Each ``plot_*`` draws into ``ax`` (default None: a new figure
outside pyplot, see :mod:`granfault.figures`) and returns the figure.

* :func:`plot_fig6` — v/v_max against f/f1 for several (A, e_g, e_b) curves (the review's
  Fig. 6); :func:`plot_f2_dissipation` — its inset, f2/f1 against 1/(1 − e²) for the
  e_g = e_b curves with the fit f2/f1 = a + b/(1 − e²) (drawn as its own panel).
* :func:`plot_energy_rates` — energy input and dissipation rates against f/f1.
* :func:`plot_vane` — the vane's ω(f) with f1 (Eq. 3.11) marked (the review's Fig. 5, top).
* :func:`plot_mu_f` — ⟨μ⟩(f) of the vibrated fault with f1, f2 (theory, Eqs. 3.9–3.10, and
  detected) marked; :func:`plot_mu_damping` — ⟨μ⟩(f) for several baths η (seed means), each
  with its Eq. 3.9 f1.
* :func:`plot_f2_stiffness` — f2·t_c against k_n per restitution: the contact time's share in
  the recovery.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import polars as pl

from granfault.figures import axes_or_new, figure_of, save_figure
from granfault.vibration.scan import CURVE_KEYS, ONSET_LEVEL, averaged, transitions_table
from granfault.vibration.theory import dissipation_factor, fit_f2_dissipation

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["bed_figures", "plot_energy_rates", "plot_f2_dissipation", "plot_f2_stiffness", "plot_fig6",
           "plot_mu_damping", "plot_mu_f", "plot_vane"]


def plot_fig6(df: pl.DataFrame, ax: Axes | None = None, *, probe: str = "cross", logy: bool = False,
              select: pl.Expr | None = None) -> Figure:
    """Fig. 6: v/v_max vs f/f1 per curve (its inset is :func:`plot_f2_dissipation`).

    ``logy`` shows the jammed floor and the unjamming near f1; ``select`` is an optional polars
    expression to keep some curves only."""
    ax = axes_or_new(ax)
    src = averaged(df.filter(pl.col("probe") == probe))
    if select is not None:
        src = src.filter(select)
    markers = "osD^v<>ph*"
    for k, ((a, eg, eb, kn), g) in enumerate(src.group_by(CURVE_KEYS, maintain_order=True)):
        g = g.sort("f")
        vmax = g.get_column("v_max")[0]
        y = g.get_column("v_over_vmax").to_numpy()
        yerr = g.get_column("v_err").to_numpy() / vmax
        if logy:
            y = np.clip(y, 1e-4, None)
            yerr = np.minimum(yerr, 0.95 * y)
        ax.errorbar(g.get_column("f_over_f1"), y, yerr=yerr, marker=markers[k % len(markers)], ms=4, lw=1, capsize=2,
                    label=f"A={a:g}, $e_g$={eg:g}, $e_b$={eb:g}" + ("" if kn == 2000 else f", $k_n$={kn:g}"))
    ax.axvline(1.0, color="0.5", ls="--", lw=0.8)
    ax.axhline(0.5, color="0.7", ls=":", lw=0.8)
    ax.axhline(ONSET_LEVEL, color="0.7", ls="-.", lw=0.8)
    ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
        ax.set_ylim(1e-4, 2)
    ax.set_xlabel("$f/f_1$,   $2\\pi f_1=\\sqrt{g/A}$ (Eq. 3.11)")
    ax.set_ylabel("$v/v_{max}$")
    ax.legend(fontsize=7, loc="upper left")
    return figure_of(ax)


def plot_f2_dissipation(df: pl.DataFrame, ax: Axes | None = None, *, probe: str = "cross") -> Figure:
    """The inset of Fig. 6: f2/f1 against 1/(1 − e²) for the e_g = e_b curves (error bars: the
    standard error of f2 over the seeds), one fit f2/f1 = a + b/(1 − e²) per (A, k_n); mixed
    pairs shown against 1/(1 − e_g e_b) as open marks."""
    ax = axes_or_new(ax)
    tr = transitions_table(averaged(df.filter(pl.col("probe") == probe))).filter(pl.col("f2_over_f1").is_finite())
    for k, ((a, kn), g) in enumerate(tr.group_by(["A", "kn"], maintain_order=True)):
        same = g.filter(pl.col("e_g") == pl.col("e_b"))
        color = f"C{k}"
        if same.height:
            x = dissipation_factor(same.get_column("e_g").to_numpy())
            y = same.get_column("f2_over_f1").to_numpy()
            # the error bars: the seeds' spread of f2 (standard error), when there are seeds
            yerr = np.nan_to_num(same.get_column("f2_seed_sem").to_numpy() / same.get_column("f1_theory").to_numpy())
            ax.errorbar(x, y, yerr=yerr, fmt="o", capsize=2, color=color, label=f"$e_g=e_b$, A={a:g}, $k_n$={kn:g}")
            if same.height >= 2:
                fit = fit_f2_dissipation(same.get_column("e_g").to_numpy(), y)
                xx = np.linspace(0, x.max() * 1.1, 20)
                ax.plot(xx, fit["intercept"] + fit["slope"] * xx, "-", color=color, lw=1,
                        label=f"fit {fit['intercept']:.1f} + {fit['slope']:.2f}/(1-e²), R²={fit['r2']:.2f}")
        mixed = g.filter(pl.col("e_g") != pl.col("e_b"))
        for row in mixed.iter_rows(named=True):
            xm = 1.0 / (1.0 - row["e_g"] * row["e_b"])
            ax.plot([xm], [row["f2_over_f1"]], "s", mfc="none", color=color)
            ax.annotate(f"({row['e_g']:g},{row['e_b']:g})", (xm, row["f2_over_f1"]), fontsize=6,
                        xytext=(3, -8), textcoords="offset points")
    ax.set_xlabel("$1/(1-e^2)$   (mixed $(e_g, e_b)$: $1/(1-e_g e_b)$, open)")
    ax.set_ylabel("$f_2/f_1$")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    if tr.height:
        ax.legend(fontsize=7)
    else:
        ax.text(0.5, 0.5, "no recovery (f2) within the scanned range", ha="center", transform=ax.transAxes)
    return figure_of(ax)


def plot_energy_rates(df: pl.DataFrame, ax: Axes | None = None, *, probe: str = "cross") -> Figure:
    """Energy input rate (filled) and dissipation rate (open) of the whole bed against f/f1."""
    ax = axes_or_new(ax)
    src = averaged(df.filter(pl.col("probe") == probe))
    for (a, eg, eb, _kn), g in src.group_by(CURVE_KEYS, maintain_order=True):
        g = g.sort("f")
        line = ax.plot(g.get_column("f_over_f1"), g.get_column("energy_input_rate"), "o-", ms=3,
                       label=f"A={a:g}, $e_g$={eg:g}, $e_b$={eb:g}")[0]
        ax.plot(g.get_column("f_over_f1"), g.get_column("dissipation_rate"), "s", mfc="none", ms=5,
                color=line.get_color())
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("$f/f_1$")
    ax.set_ylabel("rate (energy / time): input ●, dissipation □")
    ax.legend(fontsize=7)
    return figure_of(ax)


def plot_vane(df: pl.DataFrame, ax: Axes | None = None) -> Figure:
    """The vane's mean angular velocity ω against f, f1 (Eq. 3.11) dashed."""
    ax = axes_or_new(ax)
    src = averaged(df.filter(pl.col("probe") == "vane"))
    for (a, eg, eb, _kn), g in src.group_by(CURVE_KEYS, maintain_order=True):
        g = g.sort("f")
        line = ax.errorbar(g.get_column("f"), g.get_column("v"), yerr=g.get_column("v_err"), marker="o", ms=4,
                           capsize=2, label=f"A={a:g}, $e_g$={eg:g}, $e_b$={eb:g}")
        ax.axvline(g.get_column("f1")[0], ls="--", lw=0.8, color=line[0].get_color())
    ax.set_xscale("log")
    ax.set_xlabel("f (cycles per unit time)")
    ax.set_ylabel("vane ω (rad per unit time)")
    ax.legend(fontsize=7)
    return figure_of(ax)


def _mark_f2(ax: Axes, f2: float, color: str) -> None:
    """Eq. 3.10's f2 in its two readings: as 2πf2 (dashed) and literally (dash-dotted)."""
    ax.axvline(f2, color=color, ls="--", lw=1, label=f"$f_2$ Eq. 3.10 (read as 2πf₂) = {f2:.3g}")
    ax.axvline(2 * math.pi * f2, color=color, ls="-.", lw=1,
               label=f"$f_2$ Eq. 3.10 (read literally) = {2 * math.pi * f2:.3g}")


def plot_mu_f(df: pl.DataFrame, detected: dict | None = None, ax: Axes | None = None) -> Figure:
    """⟨μ⟩ against f (log axis; the f = 0 reference as a horizontal band)."""
    ax = axes_or_new(ax)
    st = df.filter(pl.col("f") == 0)
    vib = df.filter(pl.col("f") > 0).sort("f")
    ax.errorbar(vib.get_column("f"), vib.get_column("mu"), yerr=vib.get_column("mu_err"), marker="o", ms=4,
                capsize=2, color="k", label=f"vibrated, A = {vib.get_column('A')[0]:g}")
    if st.height:
        m, e = st.get_column("mu")[0], st.get_column("mu_err")[0]
        ax.axhspan(m - e, m + e, color="0.85", label="no vibration")
    f1, f2 = vib.get_column("f1_theory")[0], vib.get_column("f2_theory")[0]
    ax.axvline(f1, color="tab:blue", ls="--", lw=1, label=f"$f_1$ Eq. 3.9 (η=0) = {f1:.3g}")
    _mark_f2(ax, f2, "tab:red")
    if detected:
        for key, c in (("f1", "tab:blue"), ("f2", "tab:red")):
            v = detected.get(key)
            if v is not None and isinstance(v, float) and math.isfinite(v):
                ax.axvline(v, color=c, ls=":", lw=1.5, label=f"{key} detected = {v:.3g}")
    ax.set_xscale("log")
    ax.set_xlabel("f (cycles per unit time)")
    ax.set_ylabel("$\\langle\\mu\\rangle = F_L/F_N$")
    ax.legend(fontsize=7)
    return figure_of(ax)


def plot_mu_damping(df: pl.DataFrame, ax: Axes | None = None) -> Figure:
    """⟨μ⟩(f) of vibrated-fault scans with several baths η (column ``eta``): the mean over the
    seeds (column ``seed``) with the standard error (the larger of the seed spread and the
    block errors), the f = 0 reference at the left, and each η's Eq. 3.9 f1 dashed."""
    ax = axes_or_new(ax)
    ok = df.filter(pl.col("status") == "ok")
    for k, (eta, g) in enumerate(ok.sort("eta").group_by("eta", maintain_order=True)):
        agg = (g.group_by("f").agg(pl.col("mu").mean().alias("m"), pl.col("mu").std(ddof=1).alias("s"),
                                   pl.col("mu").count().alias("n"), pl.col("mu_err").max().alias("blk"),
                                   pl.col("f1_theory").first())
               .sort("f"))
        err = np.fmax(np.nan_to_num(agg.get_column("s").to_numpy() / np.sqrt(agg.get_column("n").to_numpy())),
                      agg.get_column("blk").to_numpy() / np.sqrt(agg.get_column("n").to_numpy()))
        vib = agg.get_column("f").to_numpy() > 0
        c = f"C{k}"
        label = f"η = {eta[0]:g} ({g.get_column('seed').n_unique()} seeds)"
        ax.errorbar(agg.get_column("f").to_numpy()[vib], agg.get_column("m").to_numpy()[vib], yerr=err[vib],
                    marker="o", ms=4, capsize=2, color=c, label=label)
        if (~vib).any():
            ax.axhline(float(agg.get_column("m").to_numpy()[~vib][0]), color=c, lw=0.8, ls=":")
        ax.axvline(float(agg.get_column("f1_theory")[0]), color=c, ls="--", lw=1)
    _mark_f2(ax, float(ok.get_column("f2_theory")[0]), "0.4")
    ax.set_xscale("log")
    ax.set_xlabel("f (cycles per unit time);  dashed: Eq. 3.9 $f_1$ of each η;  dotted: no vibration")
    ax.set_ylabel("$\\langle\\mu\\rangle = F_L/F_N$")
    ax.legend(fontsize=7)
    return figure_of(ax)


def plot_f2_stiffness(tr: pl.DataFrame, ax: Axes | None = None) -> Figure:
    """f2·t_c against k_n for each e_g = e_b (a transitions table with ``kn``, ``e_g``, ``e_b``,
    ``f2_measured`` and optionally ``f2_seed_sem``); t_c the grain–grain contact time
    (m_eff = 1/2). A recovery set by the contact time keeps f2·t_c constant; one set by
    dissipation alone keeps f2 constant, so f2·t_c falls as k_n^(−1/2) (the grey guide)."""
    from granfault.contact import contact_time

    ax = axes_or_new(ax)
    same = tr.filter((pl.col("e_g") == pl.col("e_b")) & pl.col("f2_measured").is_finite()).sort("kn")
    for k, (e, g) in enumerate(same.group_by("e_g", maintain_order=True)):
        kn = g.get_column("kn").to_numpy()
        tc = np.array([contact_time(x, 0.5, float(e[0])) for x in kn])
        y = g.get_column("f2_measured").to_numpy() * tc
        yerr = (g.get_column("f2_seed_sem").fill_nan(None).fill_null(0.0).to_numpy() * tc
                if "f2_seed_sem" in g.columns else None)
        ax.errorbar(kn, y, yerr=yerr, marker="o", capsize=2, color=f"C{k}", label=f"$e_g=e_b$ = {e[0]:g}")
        ax.plot(kn, y[0] * np.sqrt(kn[0] / kn), color=f"C{k}", ls=":", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("$k_n$ (m g / d)")
    ax.set_ylabel("$f_2 t_c$  (dotted: $f_2$ fixed, $\\propto k_n^{-1/2}$)")
    if same.height:
        ax.legend(fontsize=7)
    return figure_of(ax)


def bed_figures(df: pl.DataFrame, out: Path) -> list[Path]:
    """Write the bed figures that the table supports: fig6 (cross), energy rates, vane ω(f)."""
    out = Path(out)
    paths = []
    probes = set(df.get_column("probe").unique().to_list())

    def save(fig: Figure, name: str) -> None:
        fig.tight_layout()
        paths.append(save_figure(fig, out / name))

    if "cross" in probes:
        save(plot_fig6(df, axes_or_new(size=(7, 5))), "fig6_v_over_vmax.png")
        save(plot_f2_dissipation(df, axes_or_new(size=(6, 4.5))), "fig6_inset_f2_over_f1.png")
        save(plot_fig6(df, axes_or_new(size=(7, 5)), logy=True), "fig6_onset_log.png")
        save(plot_energy_rates(df), "energy_rates.png")
    if "vane" in probes:
        save(plot_vane(df), "vane_omega_f.png")
    return paths
