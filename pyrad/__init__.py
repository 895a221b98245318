"""pyrad: a Radiance-compatible lighting simulation renderer in Python."""

from __future__ import annotations

from pyrad.version import __version__


def read_picture(path):
    """Read a Radiance picture (or OpenEXR): returns (float32 array HxWx3, Header)."""
    from pyrad.image import read_picture as _read

    return _read(path)


def write_picture(path, rgb, header=None):
    """Write a float HxWx3 array as a Radiance picture (RGBE), or OpenEXR for '.exr' names."""
    from pyrad.image import write_picture as _write

    return _write(path, rgb, header)


def load_scene(paths, *, allow_commands=False):
    """Read and compile Radiance scene files (``pyrad oconv``): see pyrad.api.load_scene."""
    from pyrad import api

    return api.load_scene(paths, allow_commands=allow_commands)


def filter_picture(picture, header=None, *, passes=2, **options):
    """Filter, resize and expose a picture (``pyrad pfilt``): see pyrad.api.filter_picture."""
    from pyrad import api

    return api.filter_picture(picture, header, passes=passes, **options)


def falsecolor(picture, header=None, **options):
    """A false-colour luminance map with legend (``pyrad falsecolor``): see
    pyrad.api.falsecolor."""
    from pyrad import api

    return api.falsecolor(picture, header, **options)


def compare_pictures(reference, test, **options):
    """radcompare's measure of two pictures: see pyrad.api.compare_pictures."""
    from pyrad import api

    return api.compare_pictures(reference, test, **options)


def _make_render_callable() -> None:
    """``pyrad.render`` is both the renderer's package (pyrad/render/) and the function
    ``pyrad.render(scene, view, **options)``: calling the package calls pyrad.api.render, so
    ``pyrad.render.view`` and every import of the package keep working."""
    import types

    import pyrad.render as package

    class _CallableRenderPackage(types.ModuleType):
        def __call__(self, scene, view=None, **options):
            from pyrad import api

            return api.render(scene, view, **options)

    _CallableRenderPackage.__call__.__doc__ = "Render a picture: see pyrad.api.render."
    package.__class__ = _CallableRenderPackage


_make_render_callable()


def __getattr__(name):
    if name == "View":
        from pyrad.render.view import View

        return View
    raise AttributeError(f"module 'pyrad' has no attribute {name!r}")


__all__ = ["read_picture", "write_picture", "load_scene", "render", "filter_picture", "View",
           "falsecolor", "compare_pictures", "__version__"]
