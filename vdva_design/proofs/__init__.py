"""Symbolic proofs of a design (Eq. 17, Routh–Hurwitz, Lyapunov, rejection), the
decay-rate ceilings and their Markdown.
"""
