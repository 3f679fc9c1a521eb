"""Embedded C of the discrete controller: generation, the C texts, the ctypes loader
and the code metrics.
"""
