"""``python -m vdva_design`` is the ``vdva`` command."""

from vdva_design.cli import main

main()
