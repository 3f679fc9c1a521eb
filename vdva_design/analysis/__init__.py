"""Numeric analysis of a design: linear loops, Hurwitz verdicts, margins, effort,
robustness, the design check and its thresholds, frequency responses.
"""
