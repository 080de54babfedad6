"""Pooling the endogenous study over slips (review §4c(ii)–§4d with error bars).

Each input is the output directory of one ``granfault endogenous run`` (one slip). Branch points
are matched across slips by ``phase`` and ``offset`` (the lead t_s − t before the slip, the
delay t − t_e after its end), and every pooled number is the mean over slips with its standard
error (the sample standard deviation over slips / √n; slips are independent events, the branch
points of one slip are not).

- :func:`chat_at` — |Ĉ(t, ω)| at named frequencies, and the *selectivity* |Ĉ(t, ω)| / median
  over 0.3π–4π of |Ĉ(t, ·)| (1 for a flat spectrum; a line at ω gives ≫ 1).
- :func:`spectral_lines` — per slip and phase (far, near, after), the peak of the mean spectrum
  in 0.3π–4π and the line near ω_AF with its height over the spectrum's median.
- :func:`pooled_fractions` — the angle fractions of P(θ) (near 90°, below 45°, within 45° of z).
- :func:`pooled_rattlers` — both rattler criteria per slip (mean over its unperturbed branch
  points) and over slips.
- :func:`pooled_orbits` — per slip and lead, over the backbone: the median ellipticity
  (flatness), planarity and amplitude, the fraction of major axes within 30° of x (isotropic
  0.134) and of z (0.134), the median dominant frequencies of x and z, the fraction of grains
  whose x frequency is within 15 % of ω_AF, and at ω_AF (the rms displacements in 1.0π–1.5π of
  :mod:`granfault.endogenous.trajectories`) the median amplitudes along x and z, their median
  ratio z/x and the fraction of grains moving more along x than along z.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import polars as pl

from granfault.errors import InvalidParameterError

__all__ = [
    "BAND",
    "LINE_WINDOW",
    "branch_medians",
    "buckets",
    "chat_at",
    "load",
    "mean_se",
    "normalised_spectra",
    "pooled_fractions",
    "pooled_orbits",
    "pooled_rattlers",
    "spectral_lines",
]

#: Band of the selectivity's median and of the spectral peaks, rad per time unit.
BAND = (0.3 * math.pi, 4 * math.pi)
#: Where :func:`spectral_lines` looks for the line of ω_AF (1.0π–1.5π: Eq. 4.1 gives 1.2–1.3π).
LINE_WINDOW = (1.0 * math.pi, 1.5 * math.pi)


def load(dirs: Sequence[str | Path]) -> tuple[dict[str, pl.DataFrame], dict[str, dict]]:
    """The tables of several ``endogenous run`` outputs, concatenated, each row tagged with
    ``source`` (``seed<k>-slip<j>``) from the tables' metadata, and each source's metadata (that
    of its spectrum table). Two inputs of the same slip, and V = 0 inputs mixed with driven ones
    (``--keep-drive``), are refused."""
    from granfault.tables import read_parquet

    out: dict[str, list[pl.DataFrame]] = {}
    seen: dict[str, str] = {}
    metas: dict[str, dict] = {}
    drives: dict[bool, str] = {}
    for d in dirs:
        d = Path(d)
        if not (d / "spectrum.parquet").is_file():
            raise InvalidParameterError(f"invalid parameter `DIR`: {d} has no spectrum.parquet; pass the output of "
                                        f"`granfault endogenous run`")
        for f in sorted(d.glob("*.parquet")):
            df, meta = read_parquet(f)
            source = f"seed{meta['seed']}-slip{meta['slip']['slip']}"
            if f.stem == "spectrum":
                if source in seen:
                    raise InvalidParameterError(f"invalid parameter `DIR`: {d} and {seen[source]} are both {source}")
                seen[source] = str(d)
                metas[source] = meta
                drives.setdefault(bool(meta.get("keep_drive", False)), str(d))
                if len(drives) > 1:
                    raise InvalidParameterError(f"invalid parameter `DIR`: {drives[True]} kept the drive and "
                                                f"{drives[False]} did not; pool V = 0 and driven replicas apart")
            out.setdefault(f.stem, []).append(df.with_columns(pl.lit(source).alias("source")))
    return {name: pl.concat(dfs, how="diagonal_relaxed") for name, dfs in out.items()}, metas


def mean_se(df: pl.DataFrame, by: list[str], values: list[str]) -> pl.DataFrame:
    """Mean, standard error (std over rows / √n, null for one row) and n of ``values`` per ``by``."""
    aggs = []
    for v in values:
        aggs += [pl.col(v).mean().alias(f"{v}_mean"),
                 (pl.col(v).std() / pl.col(v).count().sqrt()).alias(f"{v}_se")]
    return df.group_by(by).agg(*aggs, pl.len().alias("n_slips")).sort(by)


def branch_medians(spectrum: pl.DataFrame) -> pl.DataFrame:
    """The median over :data:`BAND` of |Ĉ| of each branch point (source, component, reference,
    phase, offset) of ``spectrum``: what the selectivity and the normalised spectra divide by."""
    keys = ["source", "component", "reference", "phase", "offset"]
    return spectrum.filter(pl.col("omega").is_between(*BAND)).group_by(keys).agg(
        pl.col("C_hat").median().alias("median"))


def chat_at(spectrum: pl.DataFrame, omegas: dict[str, float]) -> pl.DataFrame:
    """Per slip and branch point: |Ĉ| at the grid ω nearest each of ``omegas`` (label → ω) and
    the selectivity (module doc). Columns: source, component, reference, phase, offset, lead,
    label, omega, C_hat, selectivity."""
    grid = np.sort(spectrum["omega"].unique().to_numpy())
    keys = ["source", "component", "reference", "phase", "offset"]
    picks = pl.DataFrame({"label": list(omegas), "omega": [float(grid[np.argmin(np.abs(grid - w))])
                                                           for w in omegas.values()]})
    return (spectrum.join(picks, on="omega").join(branch_medians(spectrum), on=keys)
            .with_columns((pl.col("C_hat") / pl.col("median")).alias("selectivity"))
            .select(*keys, "lead", "label", "omega", "C_hat", "selectivity"))


def buckets() -> pl.Expr:
    """The three phases the spectra are averaged over: ``far`` (lead > 20), ``near`` (0 < lead
    ≤ 20) and ``after`` (the slip's end)."""
    return (pl.when(pl.col("phase") == "after").then(pl.lit("after"))
            .when(pl.col("offset") > 20).then(pl.lit("far")).otherwise(pl.lit("near")))


def normalised_spectra(spectrum: pl.DataFrame) -> pl.DataFrame:
    """The rows of ``spectrum`` in :data:`BAND` with ``norm`` = |Ĉ| / its branch point's median
    over BAND (per source, component, reference, phase, offset) and ``bucket``
    (:func:`buckets`). A table without ``source`` (one slip) is one source."""
    if "source" not in spectrum.columns:
        spectrum = spectrum.with_columns(pl.lit("").alias("source"))
    keys = ["source", "component", "reference", "phase", "offset"]
    return (spectrum.filter(pl.col("omega").is_between(*BAND)).join(branch_medians(spectrum), on=keys)
            .with_columns(buckets().alias("bucket"), (pl.col("C_hat") / pl.col("median")).alias("norm")))


def spectral_lines(spectrum: pl.DataFrame, *, window: tuple[float, float] = LINE_WINDOW) -> pl.DataFrame:
    """Per slip, component, reference and bucket (:func:`buckets`): the spectrum |Ĉ| / its median
    over :data:`BAND` (:func:`normalised_spectra`) averaged over the bucket's branch points, and
    of that mean: ``omega_peak`` the ω of its maximum in BAND, ``omega_line`` and
    ``line_height`` those of its maximum inside ``window`` (default :data:`LINE_WINDOW`, around
    ω_AF), and ``line_inside`` whether that maximum is inside the window rather than on its edge
    (on the edge it is the flank of a falling spectrum, not a line). A line stands out as
    height ≫ 1."""
    by = ["source", "component", "reference", "bucket"]
    mean = normalised_spectra(spectrum).group_by(*by, "omega").agg(pl.col("norm").mean())
    peak = mean.sort("norm", descending=True).group_by(by).first().select(*by, pl.col("omega").alias("omega_peak"))
    win = mean.filter(pl.col("omega").is_between(*window))
    lo, hi = win["omega"].min(), win["omega"].max()
    line = (win.sort("norm", descending=True).group_by(by).first()
            .select(*by, pl.col("omega").alias("omega_line"), pl.col("norm").alias("line_height"),
                    ((pl.col("omega") > lo) & (pl.col("omega") < hi)).alias("line_inside")))
    return peak.join(line, on=by).sort(by)


def pooled_fractions(fractions: pl.DataFrame) -> pl.DataFrame:
    """Mean ± s.e. over slips of the angle fractions per perturbation, phase, offset, reference
    and grains."""
    return mean_se(fractions, ["perturbation", "phase", "offset", "reference", "grains"],
                   ["near_90", "below_45", "within_45_of_z"])


def pooled_rattlers(rattlers: pl.DataFrame) -> tuple[pl.DataFrame, pl.DataFrame]:
    """(per slip, over slips): the rattler fractions by holding (the adopted criterion) and by
    mean contact count, of the unperturbed branch points before the slip: mean, min and max over
    the points of a slip; then mean ± s.e. over slips."""
    before = rattlers.filter((pl.col("perturbation") == "none") & (pl.col("phase") == "before"))
    per = before.group_by("source").agg(
        *(f(pl.col(c)).alias(f"{c}_{n}") for c in ("fraction_held", "fraction_contacts")
          for n, f in (("mean", pl.Expr.mean), ("min", pl.Expr.min), ("max", pl.Expr.max))),
        pl.len().alias("branch_points")).sort("source")
    over = mean_se(per.with_columns(pl.lit("all").alias("slips")), ["slips"],
                   ["fraction_held_mean", "fraction_contacts_mean"])
    return per, over


def pooled_orbits(orbits: pl.DataFrame, omega_af: float) -> tuple[pl.DataFrame, pl.DataFrame]:
    """(per slip and lead, over slips) of the backbone orbits (module doc)."""
    bb = orbits.filter(pl.col("role") == "backbone")
    near = (pl.col("omega_x") - omega_af).abs() <= 0.15 * omega_af
    per = bb.group_by("source", "lead").agg(
        pl.col("flatness").median().alias("flatness"), pl.col("planarity").median().alias("planarity"),
        pl.col("amplitude").median().alias("amplitude"),
        (pl.col("x_theta_deg") < 30).mean().alias("major_within_30_of_x"),
        (pl.col("theta_deg") < 30).mean().alias("major_within_30_of_z"),
        (pl.col("normal_theta_deg") < 30).mean().alias("plane_within_30_of_xy"),
        pl.col("omega_x").median().alias("omega_x"), pl.col("omega_z").median().alias("omega_z"),
        near.mean().alias("omega_x_near_af"),
        pl.col("af_x").median().alias("af_x"), pl.col("af_z").median().alias("af_z"),
        (pl.col("af_z") / pl.col("af_x")).median().alias("af_z_over_x"),
        (pl.col("af_x") > pl.col("af_z")).mean().alias("af_x_above_z"),
        pl.len().alias("grains")).sort("source", "lead")
    values = [c for c in per.columns if c not in ("source", "lead", "grains")]
    return per, mean_se(per, ["lead"], values)
