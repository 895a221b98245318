"""Transparent materials: dielectric, interface (src/rt/dielectric.c) and glass (glass.c).

dielectric (5 reals: r g b transmission per unit distance, index n, Hartmann constant) and
interface (8 reals: r1 g1 b1 n1 for the inside medium, r2 g2 b2 n2 for the outside one) split
each ray at the surface into a reflected and a refracted ray, by Fresnel's equations averaged
over both polarizations, exactly as m_dielectric() computes them:
* the index is n + hartmann/500 (Hartmann's equation at Radiance's mean wavelength of 500 nm)
  for all three colours. Radiance's classic build (-DDISPERSE) adds a first-order dispersion
  sparkle toward light sources for rays leaving the material; Radiance 6 as built by CMake
  (the oracle pyrad follows) leaves it out, and so does pyrad;
* a ray whose (perturbed) normal faces away from it is inside: the normal is flipped and the
  ray itself travels in the material, so its value is attenuated over its length;
* beyond the critical angle everything is reflected;
* the refracted ray's coefficient is (1-R) times the squared index ratio (radiance changes
  with the solid angle of the beam), and it travels in the medium it enters: absorption is
  applied over the distance each ray travels inside (Radiance's cext and rayparticipate;
  pyrad.render.rays.extinction), the transmission per unit distance c giving cext = -ln c;
* shadow rays are refracted like any other (they keep their source) but never reflected: a
  crystal ball casts a shadow except where refraction happens to aim the shadow ray at the
  source.

glass (3 reals r g b transmissivity at normal incidence, or 4 with the index, default 1.52)
models a thin pane with both surfaces in one: the multiple internal reflections are summed
analytically, the transmitted ray goes straight on (TRANS, so shadow rays pass with the
transmission), and either side is the front.
"""

from __future__ import annotations

import numpy as np

from pyrad.diagnostics import warn
from pyrad.errors import SceneError
from pyrad.render.context import ShadingContext
from pyrad.render.interaction import Shading, raynormal as radiance_normal
from pyrad.scene.types import implements
from pyrad.render.rays import (AMBIENT, REFLECTED, REFRACTED, SHADOW, TRANS, all_true, any_true,
                               extinction)

FTINY = 1e-6
MEAN_LAMBDA = 500.0          # nm, where Radiance evaluates Hartmann's equation
GLASS_INDEX = 1.52           # glass.c's default refractive index


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def _normalize(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return v / np.where(length > 0, length, 1.0)


def extinction_of(transmission: np.ndarray) -> np.ndarray:
    """Extinction per unit distance from transmission per unit distance (dielectric.c's
    mylog): -ln c, 0 for c >= 1 and 100 for c below 1e-40."""
    c = np.asarray(transmission, np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        log = np.log(np.where(c > 0, c, 1.0))
    return -np.where(c < 1e-40, -100.0, np.where(c >= 1.0, 0.0, log))


def _rows(shading: Shading, rows: np.ndarray) -> Shading:
    """The shading restricted to rows (itself when that is all of them: no copy)."""
    return shading if all_true(rows) else shading.subset(rows)


def _check_reals(record, allowed: tuple[int, ...]) -> np.ndarray:
    if len(record.reals) not in allowed:
        raise SceneError(f"{record.type} '{record.name}': bad arguments (needs "
                         + " or ".join(str(k) for k in allowed)
                         + f" real arguments, got {len(record.reals)})",
                         record.file, record.line)
    return np.asarray(record.reals, np.float64)


def fresnel(cos1: np.ndarray, ratio: np.ndarray):
    """Unpolarized Fresnel reflectance as m_dielectric computes it.

    cos1: cosine of incidence (> 0), ratio: n_incident / n_transmitted.
    Returns (reflectance R, cos of the refraction angle, total internal reflection mask);
    R = 1 and cos2 = 0 where light cannot get through."""
    d2 = 1.0 - ratio * ratio * (1.0 - cos1 * cos1)
    total = (d2 < FTINY) | (cos1 <= 0.0)
    cos2 = np.sqrt(np.where(total, 1.0, d2))
    c1 = np.where(total, 1.0, cos1)
    s = (c1 - ratio * cos2) / (c1 + ratio * cos2)            # perpendicular component
    p = (1.0 / c1 - ratio / cos2) / (1.0 / c1 + ratio / cos2)  # parallel component
    refl = np.where(total, 1.0, 0.5 * (s * s + p * p))
    return refl, np.where(total, 0.0, cos2), total


@implements("dielectric", "interface")
class Dielectric:

    def __init__(self, record, ctx: ShadingContext):
        self.record = record
        self.interface = record.type == "interface"
        reals = _check_reals(record, (8,) if self.interface else (5,))
        self.color_in = reals[0:3]
        if self.interface:
            self.color_out = reals[4:7]
            if reals[7] == 0.0:
                raise SceneError(f"interface '{record.name}': zero refractive index",
                                 record.file, record.line)
            self.index = reals[3] / reals[7]       # inside over outside
        else:
            self.index = reals[3] + reals[4] / MEAN_LAMBDA
        if self.index <= 0.0:
            raise SceneError(f"{record.type} '{record.name}': refractive index must be "
                             "positive", record.file, record.line)
        # the medium rays leave into from inside a dielectric: the global one (-me)
        self.global_cext = np.asarray(ctx.params.mist_extinction, np.float64)

    def shade(self, ctx: ShadingContext, shading: Shading) -> None:
        rays = shading.rays
        n_rows = len(shading)
        rod = shading.rod
        dnorm, cos1, textured = radiance_normal(shading.normal, shading.pert, rays.direction,
                                                rod, self.record)
        inside = cos1 < 0.0
        # hastexture of dielectric.c: +1 / -1 (inside) on textured rows, 0 elsewhere
        tex_sign = np.where(textured, np.where(inside, -1.0, 1.0), 0.0)
        cos1 = np.abs(cos1)
        dnorm = np.where(inside[:, None], -dnorm, dnorm)
        ratio = np.where(inside, self.index, 1.0 / self.index)

        medium_in = extinction_of(self.color_in * shading.pcol)
        if self.interface:
            medium_out = extinction_of(self.color_out * shading.pcol)
            own = np.where(inside[:, None], medium_in, medium_out)
            beyond = np.where(inside[:, None], medium_out, medium_in)
            self._travel_in(shading, np.ones(n_rows, bool), own)
        else:
            beyond = np.where(inside[:, None], self.global_cext, medium_in)
            self._travel_in(shading, inside, medium_in)

        refl, cos2, total = fresnel(cos1, ratio)
        self._refract(ctx, shading, ~total, refl, cos1, cos2, ratio, dnorm, tex_sign, beyond)
        self._reflect(ctx, shading, refl, cos1, dnorm, tex_sign, rod)

    @staticmethod
    def _travel_in(shading: Shading, rows: np.ndarray, cext: np.ndarray) -> None:
        """The ray itself travels in this medium (m_dielectric sets r->cext): redo the
        extinction over its length, which the integrator applied with the medium the ray
        was started in, and let its children inherit the new medium."""
        rays = shading.rays
        changed = rows & np.any(rays.cext != cext, axis=1)
        if not any_true(changed):
            return
        t = shading.t[changed]
        old = extinction(rays.cext[changed], t)
        new = extinction(cext[changed], t)
        ratio = np.where(old > 0, new / np.where(old > 0, old, 1.0), 0.0)
        rays.coef = rays.coef.copy()
        rays.coef[changed] *= ratio
        rays.cext = rays.cext.copy()
        rays.cext[changed] = cext[changed]

    @staticmethod
    def _refract(ctx: ShadingContext, shading, rows, refl, cos1, cos2, ratio, dnorm, tex_sign, beyond):
        if not any_true(rows):
            return
        sub = _rows(shading, rows)
        r, c1, c2 = ratio[rows], cos1[rows], cos2[rows]
        dn, ts = dnorm[rows], tex_sign[rows]
        trans = (1.0 - refl[rows]) * r * r          # solid angle ratio
        bend = r * c1 - c2
        direction = r[:, None] * sub.direction + bend[:, None] * dn
        # a perturbed normal may send the ray back out: refract by the true normal then
        accidental = (ts != 0) & (_dot(direction, sub.normal) * ts >= -FTINY)
        if any_true(accidental):
            plain = r[:, None] * sub.direction + (bend * ts)[:, None] * sub.normal
            direction = np.where(accidental[:, None], plain, direction)
        ctx.spawn(sub, REFRACTED, _normalize(direction), np.repeat(trans[:, None], 3, axis=1),
                  cext=beyond[rows])

    @staticmethod
    def _reflect(ctx: ShadingContext, shading, refl, cos1, dnorm, tex_sign, rod):
        rows = (shading.rays.crtype & SHADOW) == 0
        if not any_true(rows):
            return
        sub = _rows(shading, rows)
        direction = sub.direction + 2.0 * cos1[rows, None] * dnorm[rows]
        ts = tex_sign[rows]
        # a perturbed normal may send the reflection into the surface: use the true one then
        accidental = (ts != 0) & (_dot(direction, sub.normal) * ts <= FTINY)
        if any_true(accidental):
            plain = sub.direction + 2.0 * rod[rows, None] * sub.normal
            direction = np.where(accidental[:, None], plain, direction)
        ctx.spawn(sub, REFLECTED, _normalize(direction), np.repeat(refl[rows, None], 3, axis=1))


@implements("glass")
class Glass:

    def __init__(self, record, ctx: ShadingContext):
        self.record = record
        reals = _check_reals(record, (3, 4))
        self.index = reals[3] if len(reals) == 4 else GLASS_INDEX
        if self.index <= 0.0:
            raise SceneError(f"glass '{record.name}': refractive index must be positive",
                             record.file, record.line)
        color = reals[:3]
        self.has_trans = color.max() > 1e-15
        self.color = np.maximum(color, 1e-15) if self.has_trans else color

    def shade(self, ctx: ShadingContext, shading: Shading) -> None:
        rod = shading.rod
        if not ctx.params.back_visible:
            back = rod <= 0.0
            if any_true(back):        # -bv-: the back of a pane is not there (raytrans)
                sub = shading.subset(back)
                ctx.spawn(sub, TRANS, sub.direction, np.ones((len(sub), 3)))
                if all_true(back):
                    return
                shading = shading.subset(~back)
                rod = rod[~back]
        shadow = (shading.rays.crtype & SHADOW) != 0
        if not self.has_trans and any_true(shadow):    # opaque: shadow rays stop here
            if all_true(shadow):
                return
            shading = shading.subset(~shadow)
            rod = rod[~shadow]
            shadow = shadow[~shadow]
        # either side is the front (flipsurface)
        flip = np.where(rod < 0.0, -1.0, 1.0)
        normal = shading.normal * flip[:, None]
        pert = shading.pert * flip[:, None]
        pnorm, pdot, textured = radiance_normal(normal, pert, shading.direction, rod * flip,
                                                self.record)
        n = self.index
        cos2 = np.sqrt((1.0 - 1.0 / (n * n)) + pdot * pdot / (n * n))
        pdot_safe = np.where(pdot > 0, pdot, FTINY)
        r1e = ((pdot - n * cos2) / (pdot + n * cos2)) ** 2
        r1m = ((1.0 / pdot_safe - n / cos2) / (1.0 / pdot_safe + n / cos2)) ** 2
        r1e, r1m = r1e[:, None], r1m[:, None]
        # transmission through the pane's thickness at this angle
        d = self.color[None, :] ** (1.0 / cos2[:, None]) if self.has_trans \
            else np.broadcast_to(self.color, (len(shading), 3))
        if self.has_trans:
            trans = (0.5 * (1 - r1e) ** 2 * d / (1 - r1e * r1e * d * d)
                     + 0.5 * (1 - r1m) ** 2 * d / (1 - r1m * r1m * d * d)) * shading.pcol
            self._transmit(ctx, shading, trans, pert, textured)
        keep = ~shadow
        if not any_true(keep):
            return
        d2 = d * d
        refl = (0.5 * r1e * (1 + (1 - 2 * r1e) * d2) / (1 - r1e * r1e * d2)
                + 0.5 * r1m * (1 + (1 - 2 * r1m) * d2) / (1 - r1m * r1m * d2))
        sub = _rows(shading, keep)
        direction = sub.direction + 2.0 * pdot[keep, None] * pnorm[keep]
        ctx.spawn(sub, REFLECTED, _normalize(direction), refl[keep])

    def _transmit(self, ctx: ShadingContext, shading, trans, pert, textured) -> None:
        rays = shading.rays
        direction = rays.direction
        bent = textured & ((rays.crtype & (SHADOW | AMBIENT)) == 0)
        if any_true(bent):
            moved = direction + 2.0 * (1.0 - self.index) * pert
            length = np.linalg.norm(moved, axis=1)
            bad = bent & (length == 0.0)
            if any_true(bad):
                warn(f"glass '{self.record.name}': bad perturbation")
            use = bent & ~bad
            direction = np.where(use[:, None], _normalize(moved), direction)
        ctx.spawn(shading, TRANS, direction, trans)
