"""probeseq: light from a sequence of light probes captured along a path (spatially varying
image-based lighting; Khoury 2009, Unger et al. 2013). pyrad's own type, no Radiance
counterpart; written and used like colorpict, on a glow of a 360-degree source:

    void probeseq yard_light
    7 red green blue yard.seq angmap.cal u v
    0
    1 1

    yard_light glow yard_glow
    0
    0
    4 1 1 1 0

    yard_glow source yard
    0
    0
    4 0 1 0 360

Strings: the channel functions (as colorpict's: of one channel, or of three like rayinit.cal's
red(r,g,b)), the sequence file (pyrad.probes.sequence), the mapping .cal file and its u and v
expressions (angmap.cal's u v for angular maps), then an optional transform. The one real
argument chooses how the probes are picked for a ray (pyrad.probes.path): 0 nearest (the path
point nearest the ray's origin), 1 projection (the path point nearest the ray's line), 2
reprojection (projection corrected for probes captured as mirror-sphere pictures: the sequence
file must give ``radius`` and ``camera``). Between the two probes around the chosen point the
value is interpolated linearly; each probe is interpolated as colorpict interpolates a picture.

For rpict/rtrace --diffuse-preview the pattern declares EnvironmentIrradiance
(pyrad.render.context): ``irradiance(points, normals, mode)`` from the sequence's diffuse
data (pyrad.probes.diffuse, NAME.diffuse.npz beside NAME.seq, else computed on first use).

The point used is the ray's origin (the point being lit), not its hit on the distant source.
Probe positions are in the pattern's coordinates: without a transform, the scene's; with one,
the frame the transform takes into the scene, like the directions the mapping sees.
"""

from __future__ import annotations

import weakref
from pathlib import Path

import numpy as np

from pyrad.diagnostics import warn
from pyrad.image import read_picture
from pyrad.patterns.calenv import environment_ray, times_matrix
from pyrad.patterns.picture import ColorPict
from pyrad.probes.diffuse import DiffuseData, data_path, digest
from pyrad.probes.path import METHODS, NEAREST, PROJECTION, REPROJECTION, ProbePath
from pyrad.probes.sequence import ProbeStack, read_sequence
from pyrad.render.context import ShadingContext
from pyrad.render.interaction import Shading
from pyrad.scene.types import implements

_STACKS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()   # ctx -> {path: stack}


@implements("probeseq")
class ProbeSequencePattern(ColorPict):
    file_position = 4
    expression_positions = (5, 6)

    def _load_picture(self, record, ctx: ShadingContext) -> None:
        self.method = self._method(record)
        path = self.named_file(3, "probe sequence")
        self.sequence = read_sequence(path)
        if self.method == REPROJECTION and (self.sequence.radius is None
                                            or self.sequence.camera is None):
            raise self.error(f"reprojection (2) needs the capture's 'radius' and 'camera' "
                             f"in {self.sequence.file}")
        self.path = ProbePath.through(self.sequence.positions)
        steps = np.linalg.norm(np.diff(self.sequence.positions, axis=0), axis=1)
        # the ambient cache keeps its records' reach below this (pyrad.render.context)
        self.variation_length = float(steps.min()) * self.frame.forward_scale
        cache = _STACKS.setdefault(ctx, {}) if ctx is not None else {}
        if path not in cache:
            cache[path] = ProbeStack.load(self.sequence, read_picture)
        self.stack = cache[path]

    def _method(self, record) -> int:
        value = record.reals[0]
        if value not in METHODS:
            choices = ", ".join(f"{k} {name}" for k, name in METHODS.items())
            raise self.error(f"the method must be one of {choices}; got {value:g}")
        return int(value)

    def irradiance(self, points: np.ndarray, normals: np.ndarray, mode: str) -> np.ndarray:
        """The irradiance (N,3) the probes give unit ``normals`` at world ``points``, from
        their diffuse data (pyrad.probes.diffuse: "sh" or "voronoi"), interpolated between
        the two probes around the path point nearest each point whatever the method (the
        data depends on the normal only: Khoury's SH preview has nearest's parallax). The
        channel functions are taken as identities (rayinit.cal's red green blue)."""
        if Path(self.record.strings[4]).name != "angmap.cal" or \
                tuple(self.record.strings[5:7]) != ("u", "v"):
            raise self.error("--diffuse-preview needs angular-map probes (angmap.cal u v)")
        data = self._diffuse_data()
        points, normals = np.asarray(points, np.float64), np.asarray(normals, np.float64)
        if not self.frame.is_identity:
            m = self.frame.inverse
            points = times_matrix(points, m[:3, :3]) + m[3, :3]
            normals = times_matrix(normals, m[:3, :3]) / self.frame.scale
        first, second, weight = self.path.weights(*self.path.nearest(points))
        return data.irradiance(mode, first, second, weight, normals)

    def _diffuse_data(self) -> DiffuseData:
        """NAME.diffuse.npz when it is that of this sequence as it is now, else computed here
        (with a warning: pyrad probeseq precompute makes it once)."""
        if getattr(self, "_diffuse", None) is None:
            path = data_path(self.sequence.file)
            data = DiffuseData.load(path) if path.is_file() else None
            if data is None or data.digest != digest(self.sequence):
                warn(f"{self.sequence.file}: {'stale' if data else 'no'} diffuse data "
                     f"({path.name}); computing it (pyrad probeseq precompute makes it once)")
                data = DiffuseData.compute(self.sequence, self.stack)
            self._diffuse = data
        return self._diffuse

    def raw_values(self, shading: Shading, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The probes' interpolated values (N,3) for each row's ray at (u, v)."""
        origin, direction = environment_ray(shading, self.frame)
        if self.method == NEAREST:
            segment, t = self.path.nearest(origin)
        elif self.method == PROJECTION:
            segment, t = self.path.projection(origin, _unit(direction))
        else:
            segment, t = self.path.reprojection(origin, _unit(direction), self.sequence.radius,
                                                self.sequence.camera)
        first, second, weight = self.path.weights(segment, t)
        from pyrad.patterns import probeseq_kernels
        pixels = self.stack.pixels
        if pixels.dtype == np.float16:
            pixels = pixels.view(np.uint16)
        return probeseq_kernels.lookup_pair(pixels, float(self.stack.height),
                                            float(self.stack.width), first, second,
                                            np.ascontiguousarray(weight, np.float64),
                                            np.ascontiguousarray(u, np.float64),
                                            np.ascontiguousarray(v, np.float64))


def _unit(direction: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(direction, axis=1, keepdims=True)
    return direction / np.where(length > 0, length, 1.0)
