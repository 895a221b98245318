"""Batches of rays as structures of arrays, and Radiance's rules for starting new rays.

Radiance traces one ray at a time, depth first; a ray's value is its own emission plus its
children's values times their coefficients. pyrad traces breadth first in batches: every ray
carries ``coef``, the product of the coefficients of all its ancestors (Radiance's raycontrib),
and whatever a ray finds is added, times ``coef``, straight into the slot of the picture sample
it belongs to. Because a ray's value is linear in its children's, both orders give the same sum.

Ray types are Radiance's bit flags (src/rt/ray.h); ``crtype`` is the union of the types of the
ray and all its ancestors.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

PRIMARY = 0o1
SHADOW = 0o2
REFLECTED = 0o4
REFRACTED = 0o10
TRANS = 0o20
AMBIENT = 0o40
SPECULAR = 0o100
# Types that start a new reflection level (Radiance's RAYREFL).
RAYREFL = SHADOW | REFLECTED | AMBIENT | SPECULAR


@dataclass
class RayBatch:
    """N rays; every field is an array whose first axis is the ray."""

    origin: np.ndarray      # (N,3) float64
    direction: np.ndarray   # (N,3) float64, unit
    tmax: np.ndarray        # (N,) float64, inf: unlimited
    coef: np.ndarray        # (N,3) float64, contribution of this ray's value to its slot
    weight: np.ndarray      # (N,) float64, Radiance's rweight (for -lw)
    depth: np.ndarray       # (N,) int16, reflection level (Radiance's rlvl)
    rtype: np.ndarray       # (N,) uint8, this ray's type
    crtype: np.ndarray      # (N,) uint8, cumulative type of the ray and its ancestors
    slot: np.ndarray        # (N,) int64, which output sample the ray contributes to
    source: np.ndarray      # (N,) int32, the light source a shadow ray aims at (-1: none)
    # (N,3) extinction coefficient of the medium the ray travels in (Radiance's cext), per
    # unit distance; zeros outside any absorbing medium (see extinction()).
    cext: np.ndarray | None = None

    def __post_init__(self):
        if self.cext is None:
            self.cext = np.zeros((len(self.slot), 3))

    def __len__(self) -> int:
        return len(self.slot)

    @classmethod
    def primary(cls, origin, direction, tmax=None, slot=None) -> "RayBatch":
        """Primary rays (eye rays of rpict, input rays of rtrace)."""
        origin = np.ascontiguousarray(origin, np.float64).reshape(-1, 3)
        n = len(origin)
        direction = np.ascontiguousarray(direction, np.float64).reshape(-1, 3)
        if tmax is None:
            tmax = np.full(n, np.inf)
        tmax = np.where(np.asarray(tmax, np.float64) > 0, tmax, np.inf)
        return cls(origin, direction, tmax,
                   np.ones((n, 3)), np.ones(n), np.zeros(n, np.int16),
                   np.full(n, PRIMARY, np.uint8), np.full(n, PRIMARY, np.uint8),
                   np.arange(n, dtype=np.int64) if slot is None else np.asarray(slot, np.int64),
                   np.full(n, -1, np.int32))

    def subset(self, index) -> "RayBatch":
        """The rays selected by a boolean mask or an index array (copies), or by a slice
        (views of this batch's arrays: cheap, but writing into them writes into this batch).
        A mask that selects every ray is taken as a slice: no copy."""
        # Spelled out field by field, without __init__: a work list makes thousands of
        # subsets of a few rays each, where the calls around the copies cost most.
        index = selection(index)
        if isinstance(index, slice):
            return _batch(self.origin[index], self.direction[index], self.tmax[index],
                          self.coef[index], self.weight[index], self.depth[index],
                          self.rtype[index], self.crtype[index], self.slot[index],
                          self.source[index], self.cext[index])
        return _batch(self.origin.take(index, 0), self.direction.take(index, 0),
                      self.tmax.take(index), self.coef.take(index, 0),
                      self.weight.take(index), self.depth.take(index),
                      self.rtype.take(index), self.crtype.take(index),
                      self.slot.take(index), self.source.take(index),
                      self.cext.take(index, 0))

    def apart(self) -> "RayBatch":
        """The same rays with slots of their own (their row numbers) and coefficients 1:
        traced apart, nothing they find reaches the original rays' sums."""
        n = len(self.slot)
        return _batch(self.origin, self.direction, self.tmax, np.ones((n, 3)), self.weight,
                      self.depth, self.rtype, self.crtype, np.arange(n, dtype=np.int64),
                      self.source, self.cext)

    @staticmethod
    def concatenate(batches: list["RayBatch"]) -> "RayBatch":
        if len(batches) == 1:
            return batches[0]
        return _batch(*(np.concatenate([getattr(b, name) for b in batches])
                        for name in FIELD_NAMES))


FIELD_NAMES = tuple(f.name for f in fields(RayBatch))
_new_batch = object.__new__


def _batch(origin, direction, tmax, coef, weight, depth, rtype, crtype, slot, source,
           cext) -> RayBatch:
    """RayBatch(...) of arrays already of the right types and shapes (cext included),
    without the dataclass's __init__ and __post_init__ (a few microseconds a batch)."""
    rays = _new_batch(RayBatch)
    rays.__dict__.update(origin=origin, direction=direction, tmax=tmax, coef=coef,
                         weight=weight, depth=depth, rtype=rtype, crtype=crtype, slot=slot,
                         source=source, cext=cext)
    return rays


def selection(index):
    """``index`` for take_rows: a slice stays, a boolean mask becomes the row numbers it
    selects, or a slice when they are one run (views instead of copies: the common cases
    "every ray but the few that ..." and "the shadow rays", which the integrator puts
    together in each group of hits)."""
    if isinstance(index, np.ndarray) and index.dtype == np.bool_:
        if all_true(index):
            return slice(None)
        rows = index.nonzero()[0]      # flatnonzero of a 1-D mask, without its wrappers
        if len(rows) and rows[-1] - rows[0] + 1 == len(rows):
            return slice(int(rows[0]), int(rows[-1]) + 1)    # one run of rows: views too
        return rows
    return index


def take_rows(array: np.ndarray, index) -> np.ndarray:
    """array[index] along the first axis; take() for row numbers (several times faster
    than fancy indexing on (N,3) arrays), the array's own method: np.take's wrappers cost
    as much again on the small batches a work list is mostly made of (1.3 against 2.1 us)."""
    if isinstance(index, slice):
        return array[index]
    return array.take(index, axis=0)


def any_true(a: np.ndarray) -> bool:
    """a.any(): whether any element is nonzero (true). count_nonzero skips the reduction
    machinery that costs a.any() and a.all() ~2 us, most of their time on the few rays of
    a work list's later steps, where shading tests a dozen masks a group."""
    return np.count_nonzero(a) != 0


def all_true(a: np.ndarray) -> bool:
    """a.all() (see any_true)."""
    return np.count_nonzero(a) == a.size


def distinct(values: np.ndarray) -> np.ndarray:
    """np.unique(values) of a 1-D integer array (its sorted distinct values), without
    np.unique's first call importing numpy.ma (~20 ms of every render's start-up)."""
    ordered = np.sort(values)
    if len(ordered) < 2:
        return ordered
    keep = np.empty(len(ordered), bool)
    keep[0] = True
    np.not_equal(ordered[1:], ordered[:-1], out=keep[1:])
    return ordered[keep]


def intensity(color: np.ndarray) -> np.ndarray:
    """Radiance's intens(): the largest component of each colour (N,3) -> (N,)."""
    return np.maximum(np.maximum(color[..., 0], color[..., 1]), color[..., 2])


def extinction(cext: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Radiance's rayparticipate() without scattering: exp(-cext*t) per channel (N,3).

    A channel whose optical depth is at most FTINY passes unchanged, beyond 92 nothing passes;
    rays that hit nothing (t = inf) travel Radiance's FHUGE."""
    t = np.where(np.isfinite(t), t, 1e10)
    depth = np.asarray(cext, np.float64) * t[:, None]
    with np.errstate(over="ignore"):
        factor = np.exp(-np.minimum(depth, 100.0))
    return np.where(depth <= 1e-6, 1.0, np.where(depth > 92.0, 0.0, factor))


def spawn(parent: RayBatch, parent_t: np.ndarray, rtype: int, origin: np.ndarray,
          direction: np.ndarray, coef: np.ndarray, max_depth: int, min_weight: float,
          rng: np.random.Generator, tmax: np.ndarray | None = None,
          source: np.ndarray | None = None, cext: np.ndarray | None = None) -> RayBatch:
    """Child rays, one per parent row, with Radiance's rayorigin() rules applied.

    ``coef`` is the child's own coefficient (Radiance's rc); the child's weight is the parent's
    times intens(coef) (at most 1). Reflections (RAYREFL types) go one level deeper; a
    transmitted ray keeps the parent's level and what is left of its distance limit. Children
    below the -lw weight or beyond the -lr depth are dropped; with -lr <= 0 Radiance's Russian
    roulette keeps a light ray with probability weight/minweight and promotes it.
    A transmitted child aims at its parent's source (``source`` overrides it). The child
    travels in the parent's medium unless ``cext`` gives another (refraction);
    its weight includes Radiance's estimate of the parent's own extinction.
    """
    coef = np.asarray(coef, np.float64)
    n = len(parent)
    rw = np.minimum(intensity(coef), 1.0)
    weight = parent.weight * rw
    if any_true(parent.cext):       # else the estimate is 1 everywhere (x * 1 is x exactly)
        weight = weight * _extinction_estimate(parent.cext, parent_t)
    reflects = bool(rtype & RAYREFL)
    depth = (parent.depth + 1 if reflects else parent.depth.copy()).astype(np.int16,
                                                                             copy=False)
    if tmax is None:
        if reflects:
            tmax = np.full(n, np.inf)
        else:
            tmax = parent.tmax - parent_t
    crtype = parent.crtype | np.uint8(rtype)
    child_coef = parent.coef * coef
    keep = weight > 0.0
    if not all_true(crtype & SHADOW):
        keep &= _survives(weight, depth, child_coef, crtype, max_depth, min_weight, rng)
    child = _batch(np.asarray(origin, np.float64), np.asarray(direction, np.float64),
                   np.asarray(tmax, np.float64), child_coef, weight, depth,
                   np.full(n, rtype, np.uint8), crtype, parent.slot,
                   _child_source(parent, reflects) if source is None
                   else np.asarray(source, np.int32),
                   parent.cext if cext is None else np.asarray(cext, np.float64))
    return child if all_true(keep) else child.subset(keep)


def _child_source(parent: RayBatch, reflects: bool) -> np.ndarray:
    """rayorigin()'s rsrc: a reflection starts afresh, a transmitted ray keeps aiming at the
    source its parent aimed at (a shadow ray passing a surface stays that source's)."""
    return np.full(len(parent), -1, np.int32) if reflects else parent.source.astype(np.int32)


def _extinction_estimate(cext: np.ndarray, t: np.ndarray) -> np.ndarray:
    """rayorigin()'s weight factor: exp(-re) with re = smallest cext times the parent's
    length, applied only when re > 0.1 (0 beyond 92)."""
    if not any_true(cext):
        return np.ones(len(t))
    least = np.minimum(np.minimum(cext[:, 0], cext[:, 1]), cext[:, 2])
    if not any_true(least > 0):
        return np.ones(len(t))
    re = np.where(least > 0, least * np.where(np.isfinite(t), t, 1e10), 0.0)
    return np.where(re > 92.0, 0.0, np.where(re > 0.1, np.exp(-np.minimum(re, 92.0)), 1.0))


def _survives(weight, depth, child_coef, crtype, max_depth, min_weight, rng):
    """Radiance's weight and depth limits (shadow rays are always kept).

    Modifies weight and child_coef in place for promoted Russian-roulette survivors."""
    is_shadow = (crtype & SHADOW) != 0
    if max_depth > 0:
        return is_shadow | ((weight >= min_weight) & (depth <= max_depth))
    keep = np.ones(len(weight), bool)
    if max_depth < 0:
        keep &= depth <= -max_depth
    light = (weight < min_weight) & ~is_shadow & keep
    if any_true(light):
        draw = rng.random(int(light.sum()))
        survive = draw <= weight[light] / min_weight
        idx = np.flatnonzero(light)
        promoted = idx[survive]
        child_coef[promoted] *= (min_weight / weight[promoted])[:, None]
        weight[promoted] = min_weight
        keep[idx[~survive]] = False
    return keep | is_shadow
