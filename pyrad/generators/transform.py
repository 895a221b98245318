"""Radiance's transform words (-t -rx -ry -rz -s -mx -my -mz -i) as 4x4 matrices.

Radiance (src/common/xf.c) keeps points as row vectors: p' = [x y z 1] M, so the translation sits in
the bottom row and the options apply left to right (M = M1 M2 ...).  ``-i N`` closes the words seen
since the previous ``-i`` (or the start) into a segment that is applied N times; the first segment
counts once.  Besides the matrix a transform carries its scale factor, negative when it mirrors, as
Radiance uses it for radii, and to decide when to reverse polygon vertex order.

xform's arrays (``-a N``) are segments whose repeat count is a copy index: ``ArrayIndex(k)`` may
stand in for the count word of a ``-i``, and ``compose_segments`` then returns a whole stack of
matrices, one per copy, computed with numpy rather than one parse per copy.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Sequence, Union

import numpy as np

from pyrad.errors import UsageError

_FLOAT_WORD = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eEdD][+-]?\d+)?")
_INT_WORD = re.compile(r"[+-]?\d+")


@dataclass(frozen=True)
class ArrayIndex:
    """Placeholder for the repeat count of an xform array: the index of array number ``which``."""
    which: int


Word = Union[str, ArrayIndex]


@dataclass
class Transform:
    """A 4x4 row-vector matrix and its (signed) scale factor."""
    matrix: np.ndarray
    scale: float = 1.0

    @classmethod
    def identity(cls) -> "Transform":
        return cls(np.eye(4), 1.0)

    @property
    def mirrored(self) -> bool:
        """True when the transform turns right-handed into left-handed (odd number of mirrors)."""
        return self.scale < 0.0

    @property
    def size(self) -> float:
        """The length factor, always positive (what radii are multiplied by)."""
        return abs(self.scale)

    def apply_points(self, points) -> np.ndarray:
        """Transform points (..., 3)."""
        pts = np.asarray(points, dtype=float)
        return pts @ self.matrix[:3, :3] + self.matrix[3, :3]

    def apply_vectors(self, vectors) -> np.ndarray:
        """Transform directions (..., 3): no translation, lengths scale with the transform."""
        return np.asarray(vectors, dtype=float) @ self.matrix[:3, :3]

    def inverse(self) -> "Transform":
        return Transform(np.linalg.inv(self.matrix), 1.0 / self.scale)

    def then(self, other: "Transform") -> "Transform":
        """This transform followed by ``other``."""
        return Transform(self.matrix @ other.matrix, self.scale * other.scale)


@dataclass
class Segment:
    """Transform words between two -i options, and how often they repeat."""
    matrix: np.ndarray
    scale: float
    count: Union[int, ArrayIndex]


def _is_float(word: Word) -> bool:
    return isinstance(word, str) and _FLOAT_WORD.fullmatch(word.strip()) is not None


def _is_int(word: Word) -> bool:
    return isinstance(word, ArrayIndex) or (
        isinstance(word, str) and _INT_WORD.fullmatch(word.strip()) is not None)


def _number(word: str) -> float:
    return float(word.strip().replace("d", "e").replace("D", "e"))


def _rotation(axis: str, degrees: float) -> np.ndarray:
    angle = (math.pi / 180.0) * degrees
    c, s = math.cos(angle), math.sin(angle)
    m = np.eye(4)
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    m[i, i] = m[j, j] = c
    m[i, j] = s
    m[j, i] = -s
    return m


def _args_ok(words: Sequence[Word], start: int, kinds: str) -> bool:
    if start + len(kinds) > len(words):
        return False
    checks = {"f": _is_float, "i": _is_int}
    return all(checks[k](words[start + n]) for n, k in enumerate(kinds))


def parse_segments(words: Sequence[Word]) -> tuple[list[Segment], int]:
    """Read transform words from the start of ``words`` as Radiance's xf() does.

    Returns the segments and the number of words used; reading stops at the first word that is
    not a well-formed transform option (the caller decides whether that is an error)."""
    segments: list[Segment] = []
    current, scale, count = np.eye(4), 1.0, 1
    i = 0
    while i < len(words):
        word = words[i]
        if not isinstance(word, str) or len(word) < 2 or word[0] != "-":
            break
        step = np.eye(4)
        letter, rest = word[1], word[2:]
        if letter == "t" and rest == "" and _args_ok(words, i + 1, "fff"):
            step[3, :3] = [_number(w) for w in words[i + 1:i + 4]]
            i += 4
        elif letter == "r" and rest in ("x", "y", "z") and _args_ok(words, i + 1, "f"):
            step = _rotation(rest, _number(words[i + 1]))
            i += 2
        elif letter == "s" and rest == "" and _args_ok(words, i + 1, "f") \
                and _number(words[i + 1]) != 0.0:
            factor = _number(words[i + 1])
            step[0, 0] = step[1, 1] = step[2, 2] = factor
            scale *= factor
            i += 2
        elif letter == "m" and rest in ("x", "y", "z"):
            axis = "xyz".index(rest)
            step[axis, axis] = -1.0
            scale = -scale
            i += 1
        elif letter == "i" and rest == "" and _args_ok(words, i + 1, "i"):
            segments.append(Segment(current, scale, count))
            count_word = words[i + 1]
            count = count_word if isinstance(count_word, ArrayIndex) else int(count_word)
            current, scale = np.eye(4), 1.0
            i += 2
            continue
        else:
            break
        current = current @ step
    segments.append(Segment(current, scale, count))
    return segments, i


def _power(matrix: np.ndarray, scale: float, count: int) -> tuple[np.ndarray, float]:
    result, factor = np.eye(4), 1.0
    for _ in range(max(count, 0)):
        result = result @ matrix
        factor *= scale
    return result, factor


def _power_stack(matrix: np.ndarray, scale: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """matrix**k and scale**k for k = 0..n-1, by repeated multiplication as Radiance does."""
    mats = np.empty((n, 4, 4))
    scales = np.empty(n)
    mats[0], scales[0] = np.eye(4), 1.0
    for k in range(1, n):
        mats[k] = mats[k - 1] @ matrix
        scales[k] = scales[k - 1] * scale
    return mats, scales


def compose_segments(segments: Sequence[Segment],
                     array_sizes: Sequence[int] = ()) -> tuple[np.ndarray, np.ndarray]:
    """Multiply the segments out.  Without arrays: a (4, 4) matrix and a scalar scale.  With
    arrays: (n_copies, 4, 4) and (n_copies,), copies ordered with the first array outermost."""
    shape = tuple(array_sizes)
    total = np.broadcast_to(np.eye(4), shape + (4, 4)).copy()
    scales = np.ones(shape)
    for seg in segments:
        if isinstance(seg.count, ArrayIndex):
            m = seg.count.which
            mats, facs = _power_stack(seg.matrix, seg.scale, shape[m])
            view = [1] * len(shape)
            view[m] = shape[m]
            total = total @ mats.reshape(tuple(view) + (4, 4))
            scales = scales * facs.reshape(view)
        else:
            mat, fac = _power(seg.matrix, seg.scale, seg.count)
            total = total @ mat
            scales = scales * fac
    if not shape:
        return total, float(scales)
    n = int(np.prod(shape))
    return total.reshape(n, 4, 4), scales.reshape(n)


def parse_transform_prefix(words: Sequence[str]) -> tuple[Transform, int]:
    """The transform at the start of ``words`` and how many words it used (like xf())."""
    segments, used = parse_segments(words)
    matrix, scale = compose_segments(segments)
    return Transform(matrix, scale), used


def parse_transform(words: Sequence[str]) -> Transform:
    """All of ``words`` as one transform; any word that is not a transform option is an error
    naming it (as in the transform arguments of colorpict, texfunc, instance ...)."""
    transform, used = parse_transform_prefix(list(words))
    if used < len(words):
        raise UsageError(f"bad transform argument at '{words[used]}'")
    return transform
