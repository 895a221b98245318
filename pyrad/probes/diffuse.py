"""The diffuse data of a probe sequence: per probe its 9 spherical-harmonic irradiance
coefficients (pyrad.probes.sh) and its Voronoi down-sampled radiance (pyrad.probes.voronoi),
computed once (``pyrad probeseq precompute``) and kept beside the sequence file.

The file, NAME.diffuse.npz beside NAME.seq (numpy's .npz: a zip of .npy arrays, read with
``numpy.load``):

    format        "pyrad probeseq diffuse 1"
    digest        sha256 of the sequence file's bytes and each picture's size and mtime: a
                  stale file (the sequence or a probe changed since) is not used
    positions     (N, 3) float64, the probes' positions, path order
    probe_size    (2,) rows, columns of every probe
    sh            (N, 9, 3) float64: coefficient k_lm per probe and RGB channel, in the order
                  sh.NAMES (Y00 Y1-1 Y10 Y11 Y2-2 Y2-1 Y20 Y21 Y22), radiance x steradian
    directions    (S, 3) float64: the Voronoi sample directions (an icosphere, level given)
    level         () int: the icosphere's subdivision level (S = 10 4^level + 2)
    solid_angle   (S,) float64: each region's solid angle in the probes (sums to 4 pi)
    radiance      (N, S, 3) float64: each region's solid-angle weighted mean radiance

Directions are the probes' own (angmap.cal's: +z at the centre of the angular map, +y up);
the probes must be angular maps.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pyrad.errors import PyradError
from pyrad.probes import sh, voronoi
from pyrad.probes.angular_pixels import angular_pixel_grid

FORMAT = "pyrad probeseq diffuse 1"
DEFAULT_LEVEL = 2
MODES = ("sh", "voronoi")
ROWS = 8192              # rows whose down-sampled probes are gathered at once


def data_path(sequence_file: str | Path) -> Path:
    """NAME.diffuse.npz beside NAME.seq."""
    return Path(sequence_file).with_suffix(".diffuse.npz")


def digest(sequence) -> str:
    """What the data depends on: the sequence file's bytes and its pictures' size and mtime."""
    h = hashlib.sha256(Path(sequence.file).read_bytes())
    for picture in sequence.pictures:
        try:
            stat = picture.stat()
            h.update(f"{picture}\0{stat.st_size}\0{stat.st_mtime_ns}\0".encode())
        except OSError:
            h.update(f"{picture}\0missing\0".encode())
    return h.hexdigest()


@dataclass
class DiffuseData:
    positions: np.ndarray
    probe_size: tuple[int, int]
    sh: np.ndarray
    directions: np.ndarray
    level: int
    solid_angle: np.ndarray
    radiance: np.ndarray
    digest: str = ""

    @classmethod
    def compute(cls, sequence, stack, level: int = DEFAULT_LEVEL) -> "DiffuseData":
        """From a ProbeSequence and its loaded ProbeStack."""
        rows, columns = stack.pixels.shape[1:3]
        grid = angular_pixel_grid(rows, columns, float(stack.height), float(stack.width))
        samples = voronoi.icosphere(level)
        radiance, solid = voronoi.downsample_stack(stack.pixels, grid, samples)
        return cls(np.asarray(sequence.positions, np.float64), (rows, columns),
                   sh.project_stack(stack.pixels, grid), np.array(samples), level, solid,
                   radiance, digest(sequence))

    def save(self, path: str | Path) -> None:
        with open(path, "wb") as f:
            np.savez(f, format=np.array(FORMAT), digest=np.array(self.digest),
                     positions=self.positions, probe_size=np.array(self.probe_size),
                     sh=self.sh, directions=self.directions, level=np.array(self.level),
                     solid_angle=self.solid_angle, radiance=self.radiance)

    @classmethod
    def load(cls, path: str | Path) -> "DiffuseData":
        try:
            with np.load(path, allow_pickle=False) as z:
                if str(z["format"]) != FORMAT:
                    raise PyradError(f"{path}: not a probe sequence's diffuse data "
                                     f"(format {str(z['format'])!r})")
                return cls(z["positions"], tuple(int(v) for v in z["probe_size"]), z["sh"],
                           z["directions"], int(z["level"]), z["solid_angle"], z["radiance"],
                           str(z["digest"]))
        except (OSError, KeyError, ValueError) as err:
            raise PyradError(f"{path}: cannot read diffuse data ({err})") from None

    def irradiance(self, mode: str, first: np.ndarray, second: np.ndarray,
                   weight: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """Irradiance (M, 3) at unit normals (M, 3) (probe frame) from probe ``first`` blended
        toward ``second`` by ``weight`` (per row): both representations are linear in the
        radiance, so blending the data is blending the irradiance."""
        w = np.asarray(weight, np.float64)
        if mode == "sh":
            k = self.sh[first] + w[:, None, None] * (self.sh[second] - self.sh[first])
            return sh.irradiance(k, normals)
        out = np.empty((len(w), 3))
        for start in range(0, len(w), ROWS):        # bounded memory: ROWS x S x 3 gathered
            part = slice(start, start + ROWS)
            a, b = (voronoi.irradiance(self.radiance[probe[part]], self.solid_angle,
                                       self.directions, normals[part])
                    for probe in (first, second))
            out[part] = a + w[part, None] * (b - a)
        return out
