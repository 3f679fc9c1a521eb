"""``python -m vdva_design`` is the ``vdva`` command."""

from vdva_design.cli import main

if __name__ == "__main__":     # not when a spawned worker (multiprocessing, Dask) re-imports it
    main()
