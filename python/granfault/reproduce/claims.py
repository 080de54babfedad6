"""The review's testable claims, one row each, in the review's order.

Copied as data from ``review-claims.md`` (the shared reference beside arXiv:1901.04858), so a
report can quote each claim with its section, figure and equation. The ids are stable: verdicts
of different runs and versions are compared by id.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["CLAIMS", "Claim", "claim"]


@dataclass(frozen=True)
class Claim:
    """One statement of the review: ``id`` (F1 … E6), ``where`` (section / figure / equation) and
    the ``text`` of the claim."""

    id: str
    where: str
    text: str


CLAIMS: tuple[Claim, ...] = (
    Claim("F1", "§2a, Fig. 7", "Under a spring drive the fault shows stick-slip: long sticks, nearly periodic large "
          "slips, and small slips (Δx_slip < 0.1 d) between them."),
    Claim("F2", "§2a", "Slip sizes follow a power law (Gutenberg–Richter-like) plus a bump of large slips; the "
          "exponent is quite independent of the model parameters."),
    Claim("F3", "§2a", "The bump's position is set by the drive stiffness k_d relative to the system size."),
    Claim("F4", "§2a", "Without gouge, large slips become less probable; for stiff drives they tend to disappear."),
    Claim("F5", "§2b", "Friction does not change the statistical properties: frictionless gouges give the same "
          "slip statistics."),
    Claim("S1", "§2b, Eq. 2.1–2.2", "The susceptibility χ_α to a short pressure drop is a linear response near "
          "microslips, proportional to the microslip size, and drops after the system re-jams."),
    Claim("S2", "§2b", "Before a large slip χ_α grows and diverges, sooner for larger α."),
    Claim("B1", "§3a, Fig. 3 left", "Block model A: stick-slip below and sliding above the line A = g(2πf)⁻² "
          "(detachment)."),
    Claim("B2", "§3a", "Block model B: its behaviour depends on the drive velocity and hardly on the vibration."),
    Claim("B3", "§3a, Fig. 3 right", "Block model C: the same first transition as A, then re-entrance into "
          "stick-slip at high frequency (balance of inertial and dissipative forces); A has no such re-entrance."),
    Claim("V1", "§3b, Eq. 3.9", "Vibrated fault (Capozza): friction drops above f1 = (η/2)[M_p/M + "
          "sqrt(M_p²/M² + 4F_N/(M A η²))], where the plate's inertia M Z̈ overcomes the load F_N plus the damping "
          "M_p η Ż (M = M_p + M_top)."),
    Claim("V2", "§3b, Eq. 3.10", "Friction recovers above f2 = sqrt(2π F_N / (M A)), where the detachment time "
          "equals the vibration period."),
    Claim("V3", "§3c, Fig. 5", "Vane under constant torque in a vibrated bed: slow below f1, fast (fluidised) "
          "between f1 and f2, slow again above f2."),
    Claim("V4", "§3c, Fig. 6, Eq. 3.11", "Cross probe under a constant force in a bed between two plates, bottom "
          "one vibrating, confined by gravity: v/v_max against f/f1 collapses at the fluidisation transition "
          "2πf1 = sqrt(g/A), and f1 does not depend on e_g or e_b."),
    Claim("V5", "§3c, Fig. 6 inset", "The recovery frequency depends on dissipation: f2/f1 ∝ (1 − e²)⁻¹ for "
          "e_g = e_b."),
    Claim("A1", "§4a–b, Eq. 4.1", "The acoustic mode of the gouge is ω_AF = (π/W) sqrt(k_n / (6 ρ d)); for W = 10, "
          "k_n = 2000 it is about 1.4–1.5π."),
    Claim("R1", "§4c(i), Fig. 8 left", "Π₋(t, ω_AF) grows as t approaches a slip; the perturbation advances the "
          "slip, defining Δt_a by Δx(t_s − Δt_a) = 0.2 Δx_slip. Π is α-independent for α < 0.05."),
    Claim("R2", "§4c(i), Fig. 8 right", "P+, σ+ and σ− give responses qualitatively like P−: even the stabilising "
          "P+ and σ− advance the slip."),
    Claim("R3", "§4c(i), Fig. 9 top", "Δt_a(ω) peaks at ω = ω_AF for all four perturbations; for P+ and σ− it "
          "approaches a Dirac delta."),
    Claim("R4", "§4c(i), Fig. 9 top", "Δt_a depends only weakly on the duration τ (text: τ = 10; caption: "
          "τ = 10/ω_AF and 1/ω_AF — ambiguous)."),
    Claim("R5", "§4c(i), Fig. 9 bottom", "ω_max ≃ ω_AF for W = 5, 7, 10, 20 and k_n = 0.1, 1, 4, 10 × 2000."),
    Claim("E1", "§4c(ii), Fig. 10 panels a–i", "C(t, t') of V = 0 replicas is irregular far before a slip, "
          "oscillates at ω ≃ ω_AF just before it, and keeps decaying oscillations after it."),
    Claim("E2", "§4c(ii), Fig. 10", "|Ĉ(t, ω_AF)| is small far from the slip, rises fast as t → t_s, peaks at the "
          "slip and decays after; at ω ≠ ω_AF, Ĉ stays small and noisy."),
    Claim("E3", "§4d, Fig. 11", "Most grains form a backbone; fewer than 10 % are rattlers."),
    Claim("E4", "§4d, Fig. 11", "Far from slips, backbone grains oscillate along x (and y, z weaker) at ω ≃ ω_AF; "
          "superposed at a common centre their trajectories lie roughly in a plane and look elliptic; rattlers "
          "move straight between collisions."),
    Claim("E5", "§4d, Fig. 12", "P(θ) of the velocity direction is sharply peaked at 90° (horizontal) far from a "
          "slip (t_s − t = 20) and spreads towards small θ close to it (t_s − t = 5)."),
    Claim("E6", "§4d, Fig. 12", "Under P+ at ω_AF, P(θ) becomes time independent with weight near θ = 0."),
)

_BY_ID = {c.id: c for c in CLAIMS}


def claim(claim_id: str) -> Claim:
    """The claim of id ``claim_id`` (e.g. ``"F1"``); an unknown id raises :class:`KeyError`."""
    return _BY_ID[claim_id]
