"""pyrad: a Radiance-compatible lighting simulation renderer in Python."""

from __future__ import annotations

from pyrad.version import __version__


def read_picture(path):
    """Read a Radiance picture (or OpenEXR): a Picture (float32 array HxWx3, Header)."""
    from pyrad import api

    return api.read_picture(path)


def write_picture(path, rgb, header=None, *, exposure=None, gamma=None):
    """Write a picture by its name's ending: .hdr/.pic RGBE, .exr OpenEXR, .png/.tif(f)
    8-bit exposed by ``exposure`` ("auto", "+N" f-stops, a multiplier): see
    pyrad.api.write_picture."""
    from pyrad import api

    return api.write_picture(path, rgb, header, exposure=exposure, gamma=gamma)


def expose(rgb, exposure="auto", gamma=None):
    """Display values in [0, 1] of a picture, exposed ("auto" as ximage -e auto, "+N"
    f-stops, a multiplier) and sRGB-encoded: see pyrad.api.expose."""
    from pyrad import api

    return api.expose(rgb, exposure, gamma)


def load_scene(paths=None, *, text=None, name="<text>", allow_commands=False):
    """Read and compile Radiance scene files or scene text (``pyrad oconv``): see
    pyrad.api.load_scene."""
    from pyrad import api

    return api.load_scene(paths, text=text, name=name, allow_commands=allow_commands)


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
    if name in ("Picture", "ProgressReport"):
        from pyrad import api

        return getattr(api, name)
    raise AttributeError(f"module 'pyrad' has no attribute {name!r}")


__all__ = ["read_picture", "write_picture", "expose", "load_scene", "render", "filter_picture",
           "View", "Picture", "ProgressReport", "falsecolor", "compare_pictures",
           "__version__"]
