"""Showing pictures for rview and ximage: a PNG always, a window only where a display exists.

There is often no display (a server, a container, CI): then the PNG is the picture, rewritten
in place (atomically, so a viewer never reads half a file) each time it changes. Where a
display exists (DISPLAY or WAYLAND_DISPLAY set) and Tk is available, the same picture is also
shown in a window; a window that cannot be opened is a warning, never an error.
"""

from __future__ import annotations

import base64
import math
import os

import numpy as np

from pyrad.diagnostics import warn
from pyrad.errors import UsageError
from pyrad.image import write_bytes
from pyrad.image.ldr import ldr_bytes


def parse_stops(text: str, option: str) -> float:
    """'-e +2' / '-e -1' / '-e 3': f-stops (powers of two), as ximage's -e and rview's -pe."""
    try:
        stops = float(text)
    except ValueError:
        raise UsageError(f"option {option} expects f-stops (+2, -1), 'auto', got '{text}'") \
            from None
    if not math.isfinite(stops) or abs(stops) > 60:
        raise UsageError(f"option {option}: exposure out of range ({text})")
    return 2.0 ** stops


def display_available() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class Display:
    """A PNG file (always) and a Tk window (when wanted and possible) showing one picture."""

    def __init__(self, png_path: str, title: str, window: bool | None = None,
                 gamma: float | None = None):
        self.png_path = png_path
        self.title = title
        self.gamma = gamma
        self.want_window = display_available() if window is None else window
        self._root = self._label = self._photo = None
        self._window_failed = False

    def show(self, rgb: np.ndarray, exposure: float) -> None:
        data = ldr_bytes(rgb, "png", exposure, self.gamma, 8)
        write_bytes(self.png_path, data)
        if self.want_window and not self._window_failed:
            self._show_in_window(data)

    def _show_in_window(self, png: bytes) -> None:
        try:
            import tkinter
            if self._root is None:
                self._root = tkinter.Tk()
                self._root.title(self.title)
                self._label = tkinter.Label(self._root)
                self._label.pack()
            self._photo = tkinter.PhotoImage(data=base64.b64encode(png))
            self._label.configure(image=self._photo)
            self._root.update()
        except Exception as exc:        # no Tk, no display, display went away
            self._window_failed = True
            warn(f"cannot show a window ({exc}); the picture is in {self.png_path}")

    @property
    def has_window(self) -> bool:
        return self._root is not None and not self._window_failed

    def poll(self) -> bool:
        """Keep the window responsive; False once the user closed it."""
        if not self.has_window:
            return False
        try:
            self._root.update()
            return bool(self._root.winfo_exists())
        except Exception:
            self._window_failed = True
            return False

    def wait_closed(self) -> None:
        if self.has_window:
            try:
                self._root.mainloop()
            except Exception:
                pass
