"""``python -m vdva_design`` is the ``vdva`` command."""

from .cli import main

main()
