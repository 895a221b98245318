"""Shared by test_api, test_first_run and test_tutorial_script: is -ab > 0 available?"""

from __future__ import annotations

import functools

TINY_SCENE = """
void plastic white
0
0
5 .5 .5 .5 0 0
white sphere ball
0
0
4 0 0 0 1
"""


@functools.lru_cache(maxsize=None)
def ambient_available() -> bool:
    """True when pyrad renders with -ab 1; False when it refuses with its '-ab' error."""
    from pyrad.errors import PyradError
    from pyrad.render.view import View
    from pyrad.scene.compile import compile_scene
    from pyrad.scene.reader import read_scene_text

    import pyrad

    scene = compile_scene(read_scene_text(TINY_SCENE, "tiny.rad"))
    view = View()
    view.vp[:] = (0, -5, 0)
    try:
        pyrad.render(scene, view, x=4, y=4, ab=1, ad=4, as_=0, ps=1)
    except PyradError as exc:
        if "-ab" in str(exc):
            return False
        raise
    return True


AMBIENT_REASON = "pyrad's ambient calculation (-ab > 0) is not available yet"
