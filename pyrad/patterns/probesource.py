"""probesource: the strength of a distant light source as a probe sequence saw it along its
path (pyrad's own type, no Radiance counterpart; written by ``pyrad mksource`` for a probe
sequence, README "Light sources out of a probe sequence").

    void probesource sun_strength
    1 walk_residual/source_1.txt
    0
    3 0.41 -0.69 0.17

    sun_strength light sun_light
    0
    0
    3 2610 2610 2610

    sun_light source sun
    0
    0
    4 0.41 -0.69 0.17 4.6

Strings: the strength file (pyrad.probes.sequence.read_strengths: ``x y z r g b`` a line,
the path's points in order and the source's strength at each, relative to the light's
radiance), then an optional transform, as colorpict's. Reals: the direction toward the source
(the `source` primitive's own), in the pattern's coordinates.

A ray's value is multiplied by the strength at the point of the path nearest the line through
the ray's ORIGIN along that fixed direction: the probeseq pattern's projection (Khoury 2009,
eq. 3.3; pyrad.probes.path), linear between the two points around it, the end point's value
beyond the ends. For a shadow ray the origin is the point being lit, and the line through it
toward the source is the line along which the sun is blocked or not (a distant source's
shadow volumes are swept along its direction), so where that line meets the path the probes
saw what this point sees. The ray's own direction is not used: a shadow ray's is jittered
over the source's disc (-dj), and the strength is already the probes' mean over the disc, so
the lookup does not depend on which of the sun's pixels a ray would have hit.

Like probeseq, it has a ``variation_length`` (the shortest spacing of its points): the
irradiance cache keeps its records' reach below it (pyrad.render.integrator).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pyrad.diagnostics import warn
from pyrad.errors import SceneError
from pyrad.patterns.calenv import environment_ray, frame_from_words, transform_start
from pyrad.probes.path import ProbePath
from pyrad.probes.sequence import read_strengths
from pyrad.render.context import ShadingContext
from pyrad.render.interaction import Shading
from pyrad.scene.types import implements
from pyrad.searchpath import find_file


@implements("probesource")
class ProbeSourcePattern:
    def __init__(self, record, ctx: ShadingContext):
        self.record = record
        strings = list(record.strings)
        start = transform_start(strings, 1)
        if start > 1:
            warn(f"{record.where()}: probesource '{record.name}': string arguments "
                 f"{' '.join(strings[1:start])!r} before the transform are not used")
        self.frame = frame_from_words(strings[start:], record)
        direction = np.asarray(record.reals, np.float64)
        length = float(np.linalg.norm(direction)) if np.isfinite(direction).all() else 0.0
        if not length > 0:
            raise self.error(f"the direction must be finite and not zero, got "
                             f"{' '.join(f'{v:g}' for v in record.reals)}")
        self.direction = direction / length
        self.strengths = read_strengths(self._named_file())
        self.path = ProbePath.through(self.strengths.positions)
        steps = np.linalg.norm(np.diff(self.strengths.positions, axis=0), axis=1)
        self.variation_length = float(steps.min()) * self.frame.forward_scale

    def error(self, message: str) -> SceneError:
        r = self.record
        return SceneError(f"{r.type} '{r.name}': {message}", r.file, r.line)

    def _named_file(self) -> str:
        record = self.record
        path = record.paths.get(0)
        if path is None or not Path(path).is_file():
            found = find_file(record.strings[0], record.file if record.file and
                              not record.file.startswith("!") else None)
            path = None if found is None else str(found)
        if path is None:
            raise self.error(f"cannot find strength file \"{record.strings[0]}\"")
        return path

    def values(self, origins: np.ndarray) -> np.ndarray:
        """The strength (N,3) for rays leaving from ``origins`` (N,3, function coordinates)."""
        origins = np.ascontiguousarray(origins, np.float64).reshape(-1, 3)
        directions = np.ascontiguousarray(np.broadcast_to(self.direction, origins.shape))
        segment, t = self.path.projection(origins, directions)
        table = self.strengths.values
        t = t[:, None]
        return table[segment] * (1.0 - t) + table[segment + 1] * t

    def apply(self, ctx: ShadingContext, shading: Shading) -> None:
        if not len(shading):
            return
        origin, _ = environment_ray(shading, self.frame)
        shading.pcol = shading.pcol * self.values(origin)
