"""vdva — virtual dynamic vibration absorbers for quadrotor motion control.

Design, prove, tune, generate and verify the controller of Beltran-Carbajal et
al., "On Active Vibration Absorption in Motion Control of a Quadrotor UAV",
Mathematics 10(2):235 (2022). Equation numbers in this package are the paper's.

The library never prints; :mod:`vdva_design.cli` is a thin layer over it.
"""

from vdva_design.design import AXES, Absorber, AxisLoop, ConfigError, Design, Vehicle, paper_design

__all__ = ["AXES", "Absorber", "AxisLoop", "ConfigError", "Design", "Vehicle", "paper_design"]
__version__ = "0.1.0"
