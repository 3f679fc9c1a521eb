"""The stages in order: one scenario run (``run_scenario``) and one build (``build``).
"""
