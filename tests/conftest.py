"""How the suite spreads over the cores (pytest-xdist, ``--dist loadgroup``; pyproject.toml).

A test file whose tests share work — a module-scoped fixture (a whole build, a tuned design)
or a memoised helper (``functools.cache``) — runs on one worker, so that work is done once;
every other test is sent to whichever worker is free, one by one. Without xdist
(``-p no:xdist`` or ``-n 0``) the groups mean nothing and the suite runs as before.
"""

from __future__ import annotations

import pytest


def _shares_work(module) -> bool:
    """True iff ``module`` memoises at module level (a ``functools.cache`` function of its own)."""
    return any(callable(v) and hasattr(v, "cache_info") and getattr(v, "__module__", None) == module.__name__
               for v in vars(module).values())


def pytest_collection_modifyitems(config, items):
    """Group the tests of a file that shares work (module notes) under that file's name."""
    for item in items:
        module = getattr(item, "module", None)
        if module is None:
            continue
        defs = getattr(getattr(item, "_fixtureinfo", None), "name2fixturedefs", {})
        scoped = any(d and d[-1].scope in ("module", "package", "session") for d in defs.values())
        if scoped or _shares_work(module):
            item.add_marker(pytest.mark.xdist_group(module.__name__))
