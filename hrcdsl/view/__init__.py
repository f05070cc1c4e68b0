"""Live view and replay of runs with Rerun (``pip install hrcdsl[view]``; ``docs/view.md``).

:mod:`hrcdsl.view.recording` turns the per-tick trace records
(``docs/trace.md``) into Rerun entities on one timeline (``tick`` and
simulated ``time``); :mod:`hrcdsl.view.session` opens a viewer, serves the
web viewer or saves a ``.rrd``. Only ``hrcdsl run --view/--record`` and
``hrcdsl view`` import this package; ``check``, ``graph`` and ``lsp`` never do.
"""

from __future__ import annotations

from types import ModuleType

from hrcdsl.errors import UsageError

EXTRA_HINT = "the viewer needs Rerun: pip install 'hrcdsl[view]' (rerun-sdk>=0.20)"


def require_rerun() -> ModuleType:
    """The ``rerun`` module; raises :class:`UsageError` naming ``hrcdsl[view]`` when missing."""
    try:
        import rerun
    except ImportError:
        raise UsageError(EXTRA_HINT) from None
    return rerun
