"""Scenarios as data: references, disturbances, noise, presets and their TOML form.

An input of the pipeline, like the design: nothing here simulates.
"""
