"""Warnings to the user, printed the way the errors are: ``pyrad: warning: ...`` on stderr.

Commands can silence them (oconv -w) with ``set_warnings_enabled(False)``.
"""

from __future__ import annotations

import sys

from pyrad.errors import printable

_enabled = True


def set_warnings_enabled(enabled: bool) -> None:
    global _enabled
    _enabled = enabled


def warnings_enabled() -> bool:
    return _enabled


def warn(message: str) -> None:
    """Print one warning line on stderr (unless warnings are switched off)."""
    if _enabled:
        print(f"pyrad: warning: {printable(message)}", file=sys.stderr)
