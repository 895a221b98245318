"""The .cal function language of Radiance, compiled to vectorized numpy.

Public API::

    from pyrad.cal import CalContext, RayEnv
    ctx = CalContext()                 # library functions + pyrad's cal/rayinit.cal
    ctx.load_file("angmap.cal")        # searched like Radiance's RAYPATH
    ctx.load_text("x(t) = cos(t);", filename="<genworm>")
    ctx.call("x", [t])                 # function of arguments -> ndarray
    ctx.value("u", {"Dx": dx, ...})    # variable over ray variables -> ndarray
    ctx.compile("u")(env)              # compile once, evaluate many batches
    ctx.defines("u")

Numeric conventions (from Radiance's calexpr.c / calfunc.c, which warn on each occurrence;
pyrad gives the same values without per-ray warnings, and never raises while evaluating):

- ``a / 0`` is 0 ("Division by zero").
- ``a ^ b`` is 0 where pow() has no real or finite result ("Illegal power"): (-8)^(1/3), 0^-1.
- Any library function (sqrt, log, acos, exp, if, select, ...) whose result is NaN or infinite
  gives 0 ("domain error" / "range error"): sqrt(-1) = 0, log(0) = 0, exp(1000) = 0.
- select(n, ...) with n rounding outside 0..count gives 0; select(0, ...) gives the count.
- + - * follow IEEE arithmetic unchecked, as in calcomp (an overflow can give infinity).
- Errors inside constant expressions folded at compile time are fatal, as in calcomp:
  SceneError "bad constant expression" / "divide by zero constant".
- Unknown variables and functions, syntax errors and unterminated comments are SceneErrors with
  the .cal file and line, raised when a definition is loaded or compiled, not per ray.

Note: the Radiance 6 binaries in pyradiance are built without the NaN/Inf check, so its rcalc
prints nan/inf for sqrt(-1), log(0); the source's documented behaviour (0) is what pyrad does.
"""

from pyrad.cal.compiler import RAY_CHANNELS, RAY_VARIABLES
from pyrad.cal.context import CalContext, RayEnv

__all__ = ["CalContext", "RayEnv", "RAY_CHANNELS", "RAY_VARIABLES"]
