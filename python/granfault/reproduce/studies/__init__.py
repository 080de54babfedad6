"""The studies of ``granfault reproduce``, one module per part of the review (see
:mod:`granfault.reproduce.plan`): ``fault`` (F1–F5), ``response`` (A1, R1–R5, S1–S2),
``endogenous`` (E1–E6), ``vibration`` (V1–V5) and ``block`` (B1–B3)."""

__all__: list[str] = []
