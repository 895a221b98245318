"""Ambient (irradiance cache) records as a structure of arrays: Radiance 6's AMBVAL.

One row per record; the fields follow src/rt/ambient.h (AMBVAL), in pyrad's units:

=========  ==========  ===============================================================
field      shape/type  meaning (Radiance 6 name)
=========  ==========  ===============================================================
position   (R,3) f8    where the hemisphere was sampled (pos)
normal     (R,3) f8    unit surface normal, oriented to the sampled side (ndir, decoded)
udir       (R,3) f8    unit tangent u axis: the first eigenvector of the Hessian, the
                       direction of the smaller radius (udir, decoded); v = normal x u
level      (R,) i2     ambient recursion level of the parent ray, 0 = first bounce (lvl)
weight     (R,) f4     weight of the parent ray, AVGREFL**level or 1.25 x ray weight
                       (weight)
radius     (R,2) f4    anisotropic validity radii along u and v, radius[0] <= radius[1]
                       (rad)
gpos       (R,2) f4    (u,v) gradient of the value w.r.t. position, per unit length,
                       relative to the value (gpos)
gdir       (R,2) f4    (u,v) gradient w.r.t. normal rotation, relative (gdir)
corral     (R,) u4     light-leak direction flags, bit k = azimuth sector
                       [k pi/16, (k+1) pi/16) about u toward v (corral)
value      (R,3) f8    the record's irradiance / pi, i.e. the mean cosine-weighted
                       radiance over the hemisphere, RGB (val)
=========  ==========  ===============================================================

The value is what multiplies a material's diffuse coefficient: Radiance's acol after
makeambient() divides out AVGREFL. Radiance stores normal and udir with encodedir() (a 32-bit
direction code) and position/radii in float; the ambient-file module (ambfile.py) does the
encoding, this module keeps decoded float64 vectors.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

AVGREFL = 0.5          # Radiance's assumed average reflectance


@dataclass
class AmbientRecords:
    position: np.ndarray
    normal: np.ndarray
    udir: np.ndarray
    level: np.ndarray
    weight: np.ndarray
    radius: np.ndarray
    gpos: np.ndarray
    gdir: np.ndarray
    corral: np.ndarray
    value: np.ndarray

    DTYPES = {"position": (np.float64, (3,)), "normal": (np.float64, (3,)),
              "udir": (np.float64, (3,)), "level": (np.int16, ()),
              "weight": (np.float32, ()), "radius": (np.float32, (2,)),
              "gpos": (np.float32, (2,)), "gdir": (np.float32, (2,)),
              "corral": (np.uint32, ()), "value": (np.float64, (3,))}

    def __post_init__(self):
        for f in fields(self):
            dtype, shape = self.DTYPES[f.name]
            array = np.ascontiguousarray(getattr(self, f.name), dtype)
            setattr(self, f.name, array.reshape((-1,) + shape))
        n = len(self.position)
        if any(len(getattr(self, f.name)) != n for f in fields(self)):
            raise ValueError("ambient record fields differ in length")

    def __len__(self) -> int:
        return len(self.position)

    @classmethod
    def empty(cls) -> "AmbientRecords":
        return cls(**{name: np.zeros((0,) + shape, dtype)
                      for name, (dtype, shape) in cls.DTYPES.items()})

    def vdir(self) -> np.ndarray:
        """The tangent v axis: normal x u (Radiance's VCROSS(uvw[1], uvw[2], uvw[0]))."""
        return np.cross(self.normal, self.udir)

    def subset(self, index) -> "AmbientRecords":
        return AmbientRecords(**{f.name: getattr(self, f.name)[index] for f in fields(self)})

    @staticmethod
    def concatenate(parts: list["AmbientRecords"]) -> "AmbientRecords":
        parts = [p for p in parts if len(p)] or [AmbientRecords.empty()]
        return AmbientRecords(**{f.name: np.concatenate([getattr(p, f.name) for p in parts])
                                 for f in fields(AmbientRecords)})
