"""The integrator's batching machinery: summing into slots, row selections, and tracing the
next batch while the current one is shaded must not change what a render computes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import pyrad.render.integrator as integrator
from pyrad.render.integrator import RenderContext, add_to_slots, modifier_order
from pyrad.render.params import RenderParams
from pyrad.render.rays import RayBatch, selection, take_rows
from pyrad.scene.compile import compile_scene
from pyrad.scene.reader import read_scene_text

# Every material family on the renderer's hot path, lit by a distant source, with nothing
# random left: no source jitter, mirror-like specular sampling (-ss 0), no Russian roulette.
SCENE = """
void light sun 0 0 3 5000 5000 5000
sun source sky 0 0 4 0.3 0.4 1 2
void plastic red 0 0 5 .7 .1 .1 .06 .1
void metal steel 0 0 5 .6 .62 .68 1 0
void metal gold 0 0 5 .75 .55 .25 .85 .2
void dielectric crystal 0 0 5 .5 .5 .5 1.5 0
void plastic floor_mat 0 0 5 .3 .3 .3 0 0
red sphere a 0 0 4 1.2 0 0.5 0.5
steel sphere b 0 0 4 -1.2 0 0.5 0.5
gold sphere c 0 0 4 0 1.2 0.5 0.5
crystal sphere d 0 0 4 0 -1.2 0.6 0.6
floor_mat polygon floor 0 0 12  -6 -6 0  6 -6 0  6 6 0  -6 6 0
"""


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 40), st.integers(0, 30000), st.integers(0, 2 ** 31 - 1))
def test_add_to_slots_sums_like_add_at(slots, rows, seed):
    rng = np.random.default_rng(seed)
    slot = rng.integers(0, slots, rows)
    value = rng.normal(size=(rows, 3))
    expected = np.zeros((slots, 3))
    np.add.at(expected, slot, value)
    result = np.zeros((slots, 3))
    add_to_slots(result, slot, value)
    np.testing.assert_allclose(result, expected, rtol=1e-12, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.booleans(), max_size=40))
def test_selection_takes_the_rows_of_the_mask(flags):
    mask = np.array(flags, bool)
    data = np.arange(3 * len(mask), dtype=np.float64).reshape(-1, 3)
    np.testing.assert_array_equal(take_rows(data, selection(mask)), data[mask])
    rows = np.flatnonzero(mask)
    np.testing.assert_array_equal(take_rows(data, selection(rows)), data[rows])


def test_selection_of_one_run_is_a_view():
    data = np.zeros((10, 3))
    mask = np.zeros(10, bool)
    mask[3:7] = True
    picked = take_rows(data, selection(mask))
    assert np.shares_memory(picked, data) and picked.shape == (4, 3)
    mask[8] = True
    assert not np.shares_memory(take_rows(data, selection(mask)), data)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(-1, 40000), max_size=60), st.integers(0, 2 ** 31 - 1))
def test_modifier_order_is_a_stable_sort_with_shadows_last(mods, seed):
    modifiers = np.array(mods, np.int64)
    last = np.random.default_rng(seed).random(len(mods)) < 0.5
    order = modifier_order(modifiers, last)
    expected = np.lexsort((np.arange(len(mods)), last, modifiers))
    np.testing.assert_array_equal(order, expected)


def _render(monkeypatch, max_batch: int, gather_misses: int = integrator.GATHER_MISSES
            ) -> tuple[np.ndarray, int]:
    monkeypatch.setattr(integrator, "MAX_BATCH", max_batch)
    monkeypatch.setattr(integrator, "GATHER_MISSES", gather_misses)
    scene = compile_scene(read_scene_text(SCENE, "batching.rad"))
    params = RenderParams.for_rpict()
    params.direct_jitter = 0.0
    params.specular_sampling = 0.0
    params.max_depth = 7                  # no Russian roulette
    ctx = RenderContext(scene, params)
    rng = np.random.default_rng(7)
    n = 20000
    origin = np.tile([0.0, -6.0, 3.0], (n, 1))
    target = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), np.zeros(n)])
    direction = target - origin
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    values = ctx.trace(RayBatch.primary(origin, direction))
    return values, ctx.ray_count


def test_the_batch_size_limit_changes_nothing(monkeypatch):
    """A work list traced in batches of at most 1024 rays gives the values of whole batches
    (only summation order differs; no random numbers are drawn here)."""
    whole, whole_rays = _render(monkeypatch, 1 << 30)
    pieces, pieces_rays = _render(monkeypatch, 1 << 10)
    assert whole_rays == pieces_rays > 20000
    assert whole.max() > 0.0
    np.testing.assert_allclose(pieces, whole, rtol=1e-9, atol=1e-12)


def test_gathering_the_misses_changes_nothing(monkeypatch):
    """Rays that hit nothing (the shadow rays that reach the sun among them) shaded step by
    step, or gathered over the work list and shaded at its end, or gathered up to a small
    MAX_BATCH at a time: the same values (only summation order differs)."""
    at_once, rays = _render(monkeypatch, 1 << 30, gather_misses=0)
    gathered, gathered_rays = _render(monkeypatch, 1 << 30, gather_misses=1 << 30)
    bounded, bounded_rays = _render(monkeypatch, 1 << 10, gather_misses=1 << 30)
    assert rays == gathered_rays == bounded_rays
    assert at_once.max() > 0.0
    np.testing.assert_allclose(gathered, at_once, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(bounded, at_once, rtol=1e-9, atol=1e-12)


def test_tracer_errors_reach_the_caller():
    scene = compile_scene(read_scene_text(SCENE, "batching.rad"))
    ctx = RenderContext(scene)
    origin = np.array([[0.0, 0.0, np.nan]])
    with pytest.raises(Exception, match="finite"):
        ctx.trace(RayBatch.primary(origin, np.array([[0.0, 0.0, -1.0]])))
