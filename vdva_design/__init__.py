"""vdva — virtual dynamic vibration absorbers for quadrotor motion control.

Design, prove, tune, generate and verify the controller of Beltran-Carbajal et
al., "On Active Vibration Absorption in Motion Control of a Quadrotor UAV",
Mathematics 10(2):235 (2022). Equation numbers in this package are the paper's.

The public API is one function per command (:mod:`vdva_design.pipeline.api`)::

    from vdva_design import load, design, prove, simulate, generate, build, compare, robust

and the design's data model (:class:`Design`, :class:`Vehicle`, :class:`AxisLoop`,
:class:`Absorber`). The library never prints; :mod:`vdva_design.cli` is a thin layer over it.
"""

from vdva_design.design import AXES, Absorber, AxisLoop, ConfigError, Design, Vehicle, paper_design
from vdva_design.pipeline.api import (
    DesignResult,
    build,
    compare,
    design,
    generate,
    load,
    prove,
    robust,
    simulate,
)

__all__ = ["AXES", "Absorber", "AxisLoop", "ConfigError", "Design", "DesignResult", "Vehicle", "build",
           "compare", "design", "generate", "load", "paper_design", "prove", "robust", "simulate"]
__version__ = "0.1.0"
