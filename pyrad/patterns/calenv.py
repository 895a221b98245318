"""The ray variables a .cal pattern or texture sees, as Radiance's src/rt/func.c defines them.

A function modifier (brightfunc, colorfunc, texfunc, colorpict, ...) may end its string
arguments with transform words (``-rz 90 -t 1 0 0``): they take the function's original
coordinates to where it sits in the scene. Radiance evaluates the function in its original
coordinates, so every ray variable is carried through the INVERSE transform (funcxf), and its
scale factor S (always positive) makes lengths consistent:

    Dx Dy Dz   ray direction  (d M) / S         (unit length again)
    Nx Ny Nz   surface normal (n M) / S         (geometric, not perturbed, not flipped)
    Px Py Pz   hit point      p M + t           (0 on a distant source: no point there)
    T          distance along the ray times S   (Radiance sums the primary path, see below)
    Ts         single-ray (shadow) distance times S
    Rdot       -cos(ray, normal), clipped to [-1, 1]  (not transformed)
    S          the scale of the inverse transform
    Tx Ty Tz   the inverse transform's translation (the world origin in function space)
    Ix..Kz     the images of the world's unit axes, divided by S
    Lu Lv      local (u,v) of a mesh; 0 on every other surface (pyrad has no meshes yet)

Here M is the 3x3 part and t the translation of the inverse transform (row vectors, as in
Radiance's xf.c). A ray that reaches a distant source (Radiance's sourcehit) has no surface:
its distance is FHUGE, its normal the reversed direction, Rdot 1 and P = (0, 0, 0).

Limitation: Radiance's T is raydist(ray, PRIMARY), the sum of the distances of the ray and
its ancestors back to the eye; pyrad's ray batches carry only each ray's own distance, so T
and Ts are exact for primary rays (all that -ab 0 rtrace and rpict see directly) and the
ray's own distance otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pyrad.errors import SceneError, UsageError
from pyrad.generators.transform import Transform, parse_transform

FHUGE = 1e10          # Radiance's "infinite" distance (rot of a ray that hit nothing)


@dataclass(frozen=True)
class FunctionFrame:
    """Radiance's funcxf for a function modifier: world coordinates -> function coordinates
    (``inverse``, with positive ``scale``), and the forward transform texfunc uses to bring
    its perturbation back into the world (``forward``, ``forward_scale``)."""

    inverse: np.ndarray          # (4,4) row-vector matrix
    scale: float
    forward: np.ndarray          # (4,4)
    forward_scale: float

    @classmethod
    def identity(cls) -> "FunctionFrame":
        return cls(np.eye(4), 1.0, np.eye(4), 1.0)

    @classmethod
    def from_transform(cls, transform: Transform) -> "FunctionFrame":
        inverse = transform.inverse()
        return cls(inverse.matrix, abs(inverse.scale), transform.matrix, abs(transform.scale))

    @property
    def is_identity(self) -> bool:
        return self.forward_scale == 1.0 and np.array_equal(self.forward, np.eye(4))

    def to_world(self, vectors: np.ndarray) -> np.ndarray:
        """A displacement given in function coordinates, back in the world: Radiance's t_func
        multiplies by the forward matrix and divides by its scale (a pure rotation remains)."""
        if self.is_identity:
            return vectors
        return times_matrix(vectors, self.forward[:3, :3]) / self.forward_scale


def times_matrix(rows: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """(N,3) row vectors times a 3x3 matrix. Spelled out: numpy's ``@`` on an (N,3) by (3,3)
    product is several times slower than three scaled rows."""
    return rows[:, 0:1] * matrix[0] + rows[:, 1:2] * matrix[1] + rows[:, 2:3] * matrix[2]


def transform_start(strings: list[str], first: int) -> int:
    """Where the transform words begin, as Radiance's getfunc() finds them: the first string
    at or after ``first`` that starts with '-' (words before it are skipped)."""
    i = first
    while i < len(strings) and not strings[i].startswith("-"):
        i += 1
    return i


def frame_from_words(words: list[str], record) -> FunctionFrame:
    """The FunctionFrame of a modifier's transform words (none: identity). A word that is not
    a transform option is Radiance's "bad transform", located at the primitive."""
    if not words:
        return FunctionFrame.identity()
    try:
        transform = parse_transform(words)
    except UsageError as err:
        raise SceneError(f"{record.type} '{record.name}': bad transform ({err})",
                         record.file, record.line) from None
    if transform.scale == 0.0 or not np.isfinite(transform.matrix).all():
        raise SceneError(f"{record.type} '{record.name}': bad transform (singular)",
                         record.file, record.line)
    return FunctionFrame.from_transform(transform)


def distant_rows(t: np.ndarray) -> np.ndarray:
    """Rows that hit a distant source (Radiance: rot >= FHUGE*.99)."""
    return ~(t < FHUGE * 0.99)


def environment_ray(shading, frame: FunctionFrame) -> tuple[np.ndarray, np.ndarray]:
    """(origin (N,3), direction (N,3)) of each row's ray in the function's coordinates: the
    lookup of a pattern on a distant source (the environment), which sees no surface point
    (P is 0 there, as in Radiance) but may depend on where the ray left from, the point being
    lit (a probe sequence chooses its probes by it)."""
    origin, direction = shading.origin, shading.direction
    if frame.is_identity:
        return origin, direction
    m = frame.inverse
    return (times_matrix(origin, m[:3, :3]) + m[3, :3],
            times_matrix(direction, m[:3, :3]) / frame.scale)


def ray_variables(shading, frame: FunctionFrame) -> dict:
    """The ray variables of every row of ``shading`` in the function's coordinates.

    Per-ray quantities are (N,) arrays; the ones that depend only on the transform (S, Tx..,
    Ix.., Lu, Lv) are scalars, which the .cal evaluator broadcasts."""
    m = frame.inverse
    scale = frame.scale
    far = distant_rows(shading.t)
    some_far = far.any()
    all_far = some_far and far.all()     # the environment's lookups: no point at all
    if frame.is_identity:
        direction, normal = shading.rays.direction, shading.normal
        point = shading.point.copy() if some_far and not all_far else shading.point
    else:
        rot = m[:3, :3]
        direction = times_matrix(shading.rays.direction, rot) / scale
        normal = times_matrix(shading.normal, rot) / scale
        point = None if all_far else times_matrix(shading.point, rot) + m[3, :3]
    distance = np.where(far, FHUGE, shading.t) * scale
    if all_far:
        point = np.zeros((len(far), 3))
    elif some_far:
        point[far] = 0.0
    rdot = np.clip(shading.rod, -1.0, 1.0)
    variables = {
        "Dx": direction[:, 0], "Dy": direction[:, 1], "Dz": direction[:, 2],
        "Nx": normal[:, 0], "Ny": normal[:, 1], "Nz": normal[:, 2],
        "Px": point[:, 0], "Py": point[:, 1], "Pz": point[:, 2],
        "T": distance, "Ts": distance, "Rdot": rdot, "S": scale,
        "Tx": m[3, 0], "Ty": m[3, 1], "Tz": m[3, 2],
        "Lu": 0.0, "Lv": 0.0,
    }
    for row, names in enumerate((("Ix", "Iy", "Iz"), ("Jx", "Jy", "Jz"), ("Kx", "Ky", "Kz"))):
        for column, name in enumerate(names):
            variables[name] = m[row, column] / scale
    return variables
