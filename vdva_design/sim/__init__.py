"""Nonlinear closed-loop simulation: plants, the CasADi loop and its compiler, the C step
in the loop, the public ``simulate``, metrics and trajectory figures.
"""
