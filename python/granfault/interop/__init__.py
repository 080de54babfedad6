"""Files other tools read and write: LAMMPS data files and the fault's LAMMPS input script
(:mod:`~granfault.interop.lammps`), LAMMPS dumps and extended XYZ (:mod:`~granfault.interop.io`),
and trajectory frames written during a run (:mod:`~granfault.interop.frames`).
"""

__all__: list[str] = []
