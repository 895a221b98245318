"""genworm against Radiance's genworm."""

import io

import numpy as np
import pytest

from radtext import assert_same_primitives, parse_rad


def _pyrad(args):
    from pyrad.generators.genworm import generate
    from pyrad.scene.writer import write_primitives
    buf = io.StringIO()
    write_primitives(generate(args), buf)
    return buf.getvalue()


CASES = [
    ["tmat", "tworm", "0", "5*sin(t)", "5*cos(t)", ".4-(.5-t)*(.5-t)", "8"],
    ["black_matte", "twist", "cos(2*PI*t)*(1+0.1*cos(30*PI*t))", "0.06+0.1+0.1*sin(30*PI*t)",
     "sin(2*PI*t)*(1+0.1*cos(30*PI*t))", "0.06", "200"],
    ["m", "w", "t", "t*t", "0", "0.1+0.2*t", "5", "-e", "k=3"],
    ["m", "w", "t", "0", "0", "0.3", "3.6"],
]


@pytest.mark.oracle
@pytest.mark.parametrize("args", CASES, ids=lambda a: a[1])
def test_genworm_matches_radiance(radiance, args):
    expected = radiance.run("genworm", *args).stdout
    assert_same_primitives(_pyrad(args), expected)


def test_structure_spheres_and_cones():
    recs = parse_rad(_pyrad(CASES[0]))
    assert [r.name for r in recs[:4]] == ["tworm.s0", "tworm.c1", "tworm.s1", "tworm.c2"]
    assert len(recs) == 2 * 8 + 1
    # each cone touches both spheres: its end radius is sqrt(r^2 - (offset along axis)^2)
    s0, cone = recs[0], recs[1]
    centre, r = np.array(s0.reals[:3]), s0.reals[3]
    end = np.array(cone.reals[:3])
    assert np.isclose(np.sum((end - centre) ** 2) + cone.reals[6] ** 2, r * r)


def test_errors():
    from pyrad.errors import PyradError
    from pyrad.generators.genworm import generate
    with pytest.raises(PyradError, match="negative radius"):
        generate(["m", "w", "t", "0", "0", "0.1-t", "4"])
    with pytest.raises(PyradError, match="segments"):
        generate(["m", "w", "t", "0", "0", "0.1", "0"])
    with pytest.raises(PyradError):
        generate(["m", "w", "t", "0", "0"])
