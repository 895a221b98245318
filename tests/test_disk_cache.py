"""pyrad.disk_cache: parsed .cal files and quadric trees read back from disk are what parsing
and building give, and a broken, unwritable or disabled cache only costs the time."""

from __future__ import annotations

import numpy as np
import pytest

from pyrad import disk_cache
from pyrad.cal import context as cal_context
from pyrad.cal.context import CalContext
from pyrad.geometry import quadric_bvh
from pyrad.geometry.cone import Cones
from pyrad.geometry.quadric_bvh import QuadricIndex
from pyrad.geometry.ring import Rings
from pyrad.geometry.sphere import Spheres

CAL = "u = Dx * 2 + .5;\nv(a, b) = a * b + if(a, 1, 2);\n"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    root = tmp_path / "cache"
    monkeypatch.setenv(disk_cache.CACHE_VARIABLE, str(root))
    cal_context._parse_file_cached.cache_clear()
    yield root
    cal_context._parse_file_cached.cache_clear()


def _values(path):
    ctx = CalContext()
    ctx.load_file(path)
    dx = np.linspace(-1, 1, 9)
    return ctx.value("u", {"Dx": dx}), ctx.call("v", [dx, dx + 1])


def test_cal_file_read_back_evaluates_the_same(cache, tmp_path):
    path = tmp_path / "f.cal"
    path.write_text(CAL)
    first = _values(path)
    entries = sorted((cache / "cal").iterdir())
    assert len(entries) == 2                     # rayinit.cal and f.cal
    cal_context._parse_file_cached.cache_clear()
    parsed = cal_context._parse_cached(CAL, str(path))
    assert cal_context._parse_file_cached(CAL, str(path)) == parsed
    second = _values(path)
    assert all(np.array_equal(a, b) for a, b in zip(first, second))
    path.write_text(CAL.replace("2 + .5", "3"))   # a changed file is parsed anew
    cal_context._parse_file_cached.cache_clear()
    assert np.array_equal(_values(path)[0], 3 * np.linspace(-1, 1, 9))


def test_broken_entry_is_parsed_again(cache, tmp_path):
    path = tmp_path / "f.cal"
    path.write_text(CAL)
    first = _values(path)
    for entry in (cache / "cal").iterdir():
        entry.write_bytes(b"not a pickle")
    cal_context._parse_file_cached.cache_clear()
    assert np.array_equal(_values(path)[0], first[0])


def test_disabled_or_unwritable_cache(tmp_path, monkeypatch):
    path = tmp_path / "f.cal"
    path.write_text(CAL)
    monkeypatch.setenv(disk_cache.CACHE_VARIABLE, "")
    assert disk_cache.cache_root() is None
    cal_context._parse_file_cached.cache_clear()
    expected = _values(path)[0]
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv(disk_cache.CACHE_VARIABLE, str(blocker / "below"))
    cal_context._parse_file_cached.cache_clear()
    assert np.array_equal(_values(path)[0], expected)
    cal_context._parse_file_cached.cache_clear()


def _crowd(rng, ns=80, nc=60, nr=10):
    spheres = Spheres.from_arrays(rng.uniform(-10, 10, (ns, 3)), rng.uniform(0.2, 1.5, ns),
                                  rng.random(ns) < 0.3, np.arange(ns))
    p0 = rng.uniform(-10, 10, (nc, 3))
    r0 = rng.uniform(0.1, 1, nc)
    cones = Cones.from_arrays(p0, p0 + rng.uniform(-3, 3, (nc, 3)), r0, r0, rng.random(nc) < 0.3,
                              np.arange(nc))
    rings = Rings.from_arrays(rng.uniform(-10, 10, (nr, 3)), rng.normal(size=(nr, 3)),
                              rng.uniform(0, 0.5, nr), rng.uniform(0.6, 2, nr), np.arange(nr))
    return spheres, cones, rings


def test_quadric_tree_read_back_is_the_built_one(cache, monkeypatch):
    families = _crowd(np.random.default_rng(7))
    fresh = QuadricIndex(families)
    assert len(fresh) >= quadric_bvh.CACHE_MIN_QUADRICS
    assert len(list((cache / "quadric_bvh").iterdir())) == 1
    monkeypatch.setattr(quadric_bvh, "_sah_build", None)     # must not be needed now
    again = QuadricIndex(families)
    for name in ("node_lo", "node_hi", "node_left", "node_right", "node_first",
                 "node_count", "order", "node_lo64", "node_hi64", "depth"):
        assert np.array_equal(getattr(fresh, name), getattr(again, name)), name


def test_a_cache_entry_is_untrusted_input(tmp_path, monkeypatch):
    """A parse read back must be parse_text's shapes only: an entry holding another class
    (which could run code when read) or an operator that is not one of + - * / ^ (which the
    compiler writes into generated source) is ignored and the text parsed again."""
    import dataclasses
    import os
    import pickle
    from pyrad.cal import context
    from pyrad.cal.parser import Bin, Num
    monkeypatch.setenv(disk_cache.CACHE_VARIABLE, str(tmp_path))
    text = "a(x) = x^2 + 1.5*$1; b = select(1, 2, -3) / a(2);\n"
    context._parse_file_cached.cache_clear()
    fresh = context._parse_file_cached(text, "t.cal")
    entry = next((tmp_path / "cal").iterdir())
    context._parse_file_cached.cache_clear()
    monkeypatch.setattr(context, "_parse_cached", lambda *a: pytest.fail("parsed again"))
    assert context._parse_file_cached(text, "t.cal") == fresh       # read from disk
    monkeypatch.undo()
    monkeypatch.setenv(disk_cache.CACHE_VARIABLE, str(tmp_path))
    ran = tmp_path / "ran"

    class Evil:
        def __reduce__(self):
            return (os.mkdir, (str(ran),))

    code = dataclasses.replace(fresh[0], body=Bin("+ __import__('os').getpid() +",
                                                  Num(1.0), Num(2.0)))
    for tampered in (pickle.dumps(Evil()), pickle.dumps((code, *fresh[1:]))):
        entry.write_bytes(tampered)
        context._parse_file_cached.cache_clear()
        assert context._parse_file_cached(text, "t.cal") == fresh
    assert not ran.exists()
    context._parse_file_cached.cache_clear()
