"""Accuracy of the integrator: work-precision studies (:mod:`~granfault.accuracy.integrator`),
the stability matrix (:mod:`~granfault.accuracy.stability`), and the ``granfault accuracy`` /
``stability`` commands (:mod:`~granfault.accuracy.cli`).
"""

__all__: list[str] = []
