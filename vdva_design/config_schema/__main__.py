"""``python3 -m vdva_design.config_schema --markdown | --json-schema``: print a generated file.

``--markdown`` prints ``docs/config.md`` (:func:`~vdva_design.config_schema.render.markdown_reference`),
``--json-schema`` prints ``docs/vdva-config.schema.json``
(:func:`~vdva_design.config_schema.render.json_text`)::

    python3 -m vdva_design.config_schema --markdown > docs/config.md
    python3 -m vdva_design.config_schema --json-schema > docs/vdva-config.schema.json
"""

from __future__ import annotations

import argparse
import sys

from vdva_design.config_schema.render import json_text, markdown_reference


def main(argv: list[str] | None = None) -> int:
    """Print the file the option names; return the exit code."""
    parser = argparse.ArgumentParser(prog="python3 -m vdva_design.config_schema",
                                     description="Print a file generated from the CONFIG schema.")
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--markdown", action="store_true", help="the reference, docs/config.md")
    group.add_argument("--json-schema", action="store_true",
                       help="the JSON Schema, docs/vdva-config.schema.json")
    args = parser.parse_args(argv)
    sys.stdout.write(markdown_reference() if args.markdown else json_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
