"""The CONFIG's schema: every key of the TOML file declared once, and what comes from it.

Each key of a CONFIG is one :class:`~vdva_design.config_schema.keys.Key`: its dotted path
(``AXIS``, ``REF_AXIS``, ``NAME`` stand for an axis, a planned-reference axis and a
scenario's name; ``[]`` for an entry of an array of tables), its type, unit, default (the
paper's design where it has one), allowed range or choices, and one sentence. From those
declarations come:

- the range checks of :func:`vdva_design.validation.check_value` (the bounds, the units);
- ``docs/config.md``, the reference (:func:`~vdva_design.config_schema.render.markdown_reference`);
- ``docs/vdva-config.schema.json``, a JSON Schema (draft 2020-12) that TOML editors read
  (:func:`~vdva_design.config_schema.render.json_schema`);
- the commented starter CONFIG of ``vdva init``
  (:func:`~vdva_design.config_schema.starter.starter_config`).

Modules: :mod:`~vdva_design.config_schema.keys` (the :class:`Key` value, the placeholders),
:mod:`~vdva_design.config_schema.design_keys` (``[vehicle]``, ``[controller]``,
``[axes.AXIS]``), :mod:`~vdva_design.config_schema.stage_keys` (``[tuning]``, ``[plant]``,
``[build]``, ``[robust]``), :mod:`~vdva_design.config_schema.scenario_keys`
(``[scenarios.NAME]``), :mod:`~vdva_design.config_schema.schema` (all of them, looked up by a
concrete path), :mod:`~vdva_design.config_schema.render` and
:mod:`~vdva_design.config_schema.starter`. ``python3 -m vdva_design.config_schema --markdown``
prints the reference, ``--json-schema`` the JSON Schema.
"""
