"""The one model: SymPy equations (Eq. 3, Eqs. 13–16), the per-axis loop, the coefficient
map, the CasADi bridge, the discrete controller step and the rotor forces (Eq. 1).
"""
