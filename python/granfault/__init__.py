"""granfault: discrete-element simulations of granular faults and vibrated granular media.

Units everywhere: grain mass m = 1, grain diameter d = 1, time sqrt(m/k_d) = 1.

The shared parts sit at the top (:mod:`granfault.system`, :mod:`granfault.laws`,
:mod:`granfault.contact`, :mod:`granfault.tables`, :mod:`granfault.sweep`,
:mod:`granfault.errors`); each study is a subpackage holding its scene, protocol, analysis,
plots and command line: :mod:`granfault.fault`, :mod:`granfault.replicas`,
:mod:`granfault.endogenous`, :mod:`granfault.vibration`, :mod:`granfault.block`,
:mod:`granfault.accuracy`, with :mod:`granfault.interop` (LAMMPS, OVITO files) and
:mod:`granfault.cli` (the ``granfault`` command).
"""

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _version

try:
    __version__ = _version("granfault")
except PackageNotFoundError:  # running from a source tree without an install
    __version__ = "0.0.0+unknown"

from granfault.contact import Contact
from granfault.errors import (
    GranfaultError,
    InstabilityError,
    Interrupted,
    InvalidParameterError,
    InvalidTypeError,
    RunDirectoryError,
    SnapshotError,
)
from granfault.fault.scene import Fault, FaultParams
from granfault.laws import Fixed, Free, Pulse, Spring, Vibration
from granfault.system import SCHEMES, Body, System, instruction_sets, run_many
from granfault.vibration.bed import BedParams, ShakenBed

__all__ = [
    "SCHEMES",
    "BedParams",
    "Body",
    "Contact",
    "Fault",
    "FaultParams",
    "Fixed",
    "Free",
    "GranfaultError",
    "InstabilityError",
    "Interrupted",
    "InvalidParameterError",
    "InvalidTypeError",
    "Pulse",
    "RunDirectoryError",
    "ShakenBed",
    "SnapshotError",
    "Spring",
    "System",
    "Vibration",
    "__version__",
    "instruction_sets",
    "run_many",
]
