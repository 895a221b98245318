"""genbox against Radiance's genbox, number by number."""

import pytest

from conftest import run_pyrad
from radtext import assert_same_primitives, parse_rad

CASES = [
    "m b 1 2 3",
    "tmat tbox 1 2 3 -i -b .1",
    "m b 1 2 3 -i",
    "gray_plastic pedestal_top 8 0.5 8 -r 0.08",
    "gray_plastic pedestal_shaft 6 16 6",
    "m b 1 2 3 -b .2",
    "m b 1 2 3 -r .01",
    "m b 2 2 2 -r .5",
    "m b 1 2 3 -r .1 -n 2",
    "m b 1 2 3 -r .2 -n 3",
    "m b 1 2 3 -r .2 -n 9",
    "m b 1 2 3 -r .1 -i",
    "m b 1 2 3 -r .3 -i -n 4",
]


@pytest.mark.oracle
@pytest.mark.parametrize("args", CASES)
def test_genbox_matches_radiance(radiance, args):
    from pyrad.generators.genbox import generate
    from pyrad.scene.writer import write_primitives
    import io
    expected = radiance.run("genbox", *args.split()).stdout
    buf = io.StringIO()
    write_primitives(generate(args.split()), buf)
    assert_same_primitives(buf.getvalue(), expected)


def test_genbox_names_and_normals():
    from pyrad.generators.genbox import generate
    import numpy as np
    prims = generate("m b 1 2 3".split())
    assert [p.name for p in prims] == ["b.1540", "b.4620", "b.2310", "b.3267", "b.5137",
                                       "b.6457"]
    centre = np.array([0.5, 1, 1.5])
    for inward, sign in ((False, 1), (True, -1)):
        for p in generate("m b 1 2 3".split() + (["-i"] if inward else [])):
            v = np.array(p.reals).reshape(-1, 3)
            normal = np.cross(v[1] - v[0], v[2] - v[1])
            assert sign * normal @ (v.mean(axis=0) - centre) > 0


def test_command_prints_header_and_rejects_bad_input():
    r = run_pyrad("genbox", "m", "b", "1", "2", "3", "-b", "0.1", check=True)
    text = r.stdout.decode()
    assert text.startswith("# genbox m b 1 2 3 -b 0.1\n")
    assert len(parse_rad(text)) == 26
    for bad in (["m", "b", "1", "0", "3"], ["m", "b", "1", "2", "3", "-r", "-1"],
                ["m", "b", "1", "2", "3", "-x"], ["m", "b", "1", "2", "3", "-o"],
                ["m", "b", "x", "2", "3"], ["m", "b", "1", "2"]):
        r = run_pyrad("genbox", *bad)
        assert r.returncode == 2 and b"Traceback" not in r.stderr and r.stderr
