"""illum surfaces as Radiance's m_light treats them (issue 14, items 2 and 3).

An illum is a light source for the shadow rays aimed at it and its alternate material for
every other ray, with two exceptions m_light makes before passing a ray on: an ambient or
specular ray reaching its front gets nothing (badcomponent: its light already came in as a
source), and so does a shadow ray aimed at another illum or glow (illumblock). The illum's
own patterns shape only the light it emits (m_light calls raytexture() last).

Values are rtrace's, pyrad's against Radiance 6's on the same scene. Most settings make them
deterministic (-ab 0, or ambient rays that can only see black or nothing); the one -ab 1
comparison with a bright sky uses -u- (pyrad's numbers are then the same every run).
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_pyrad

SKY_AND_WINDOW_TEMPLATE = """void glow skyglow 0 0 4 10 10 10 0
skyglow source sky 0 0 4 0 0 1 180
void glass clear 0 0 3 .92 .92 .92
{modifier} illum ill 1 clear 0 3 5 5 5
ill polygon window 0 0 12  -1 -1 1  -1 1 1  1 1 1  1 -1 1
"""
SKY_AND_WINDOW = SKY_AND_WINDOW_TEMPLATE.replace("{modifier}", "void")
# the issue's scene: the window over a grey floor, open to the sky around it
FLOOR = """void plastic grey 0 0 5 .5 .5 .5 0 0
grey polygon floor 0 0 12  -5 -5 0  5 -5 0  5 5 0  -5 5 0
"""
OPEN_FLOOR = SKY_AND_WINDOW + FLOOR
PATTERNED = SKY_AND_WINDOW_TEMPLATE.replace(
    "{modifier}", "void brightfunc dist 2 3 .\n0\n0\ndist") + FLOOR
# the window as the ceiling of a black room: ambient rays from the floor see black walls or
# the window's front, so Radiance's irradiance at -ab 1 is the direct light alone, exactly
CLOSED_ROOM = SKY_AND_WINDOW + """void plastic black 0 0 5 0 0 0 0 0
black polygon floor 0 0 12  -1 -1 0  1 -1 0  1 1 0  -1 1 0
black polygon west 0 0 12  -1 -1 0  -1 1 0  -1 1 1  -1 -1 1
black polygon east 0 0 12  1 -1 0  1 -1 1  1 1 1  1 1 0
black polygon south 0 0 12  -1 -1 0  -1 -1 1  1 -1 1  1 -1 0
black polygon north 0 0 12  -1 1 0  1 1 0  1 1 1  -1 1 1
"""
# a bright illum above a dim one: shadow rays aimed at the upper one meet the lower one's
# front, where Radiance stops them
STACKED = """void glass clear 0 0 3 .92 .92 .92
void illum low 1 clear 0 3 5 5 5
low polygon lower 0 0 12  -1 -1 1  -1 1 1  1 1 1  1 -1 1
void illum high 1 clear 0 3 20 20 20
high polygon upper 0 0 12  -1 -1 2  -1 1 2  1 1 2  1 -1 2
void plastic grey 0 0 5 .5 .5 .5 0 0
grey polygon floor 0 0 12  -5 -5 0  5 -5 0  5 5 0  -5 5 0
"""
UP_FROM_FLOOR = b"0 0 0.001 0 0 1\n"
AMBIENT = ["-ab", "1", "-aa", "0", "-ad", "4096", "-lw", "1e-5", "-u-"]


def _rtrace_both(radiance, tmp_path, scene: str, rays: bytes, *options) -> tuple:
    (tmp_path / "s.rad").write_text(scene)
    (tmp_path / "r.oct").write_bytes(radiance.run("oconv", "s.rad", cwd=tmp_path).stdout)
    (tmp_path / "p.oct").write_bytes(run_pyrad("oconv", "s.rad", cwd=tmp_path,
                                               check=True).stdout)
    args = ["-h", "-ov", *options]
    theirs = radiance.run("rtrace", *args, "r.oct", input=rays, cwd=tmp_path).stdout
    ours = run_pyrad("rtrace", *args, "p.oct", input=rays, cwd=tmp_path, check=True).stdout
    return (np.array(ours.split(), float).reshape(-1, 3),
            np.array(theirs.split(), float).reshape(-1, 3))


@pytest.mark.oracle
@pytest.mark.parametrize("bounces", [["-ab", "0"], AMBIENT])
def test_ambient_rays_get_nothing_from_an_illums_front(radiance, tmp_path, bounces):
    """Radiance 8.748 at -ab 0 and at -ab 1 (nothing else lights the floor); pyrad counted the
    sky through the window's glass a second time at -ab 1 (23.25)."""
    ours, theirs = _rtrace_both(radiance, tmp_path, CLOSED_ROOM, UP_FROM_FLOOR, "-I+",
                                *bounces)
    assert theirs[0, 0] == pytest.approx(8.748, abs=1e-3)
    np.testing.assert_allclose(ours, theirs, rtol=1e-5)


@pytest.mark.oracle
def test_the_issues_open_floor_at_one_bounce(radiance, tmp_path):
    """The issue's scene: Radiance 22.74 (direct 8.75 and the sky around the window), pyrad
    37.4 before. Tolerance: pyrad's -u+ runs spread 22.67-22.77 (its 4096 hemisphere
    samples), Radiance's -u- and -u+ 22.742 and 22.751; 1 % is beyond both and 60 times
    below the error."""
    ours, theirs = _rtrace_both(radiance, tmp_path, OPEN_FLOOR, UP_FROM_FLOOR, "-I+", *AMBIENT)
    assert theirs[0, 0] == pytest.approx(22.75, abs=0.05)
    np.testing.assert_allclose(ours, theirs, rtol=0.01)


@pytest.mark.oracle
@pytest.mark.parametrize("sampling", [["-ds", "0", "-dj", "0"], []])
def test_shadow_rays_for_an_illum_stop_at_another_illum(radiance, tmp_path, sampling):
    """Radiance 20.04 with each source sampled at its centre (-ds 0), 8.745 with its default
    subdivision; pyrad passed the rays aimed at the upper illum through the lower one's glass
    (36.96 at -ds 0)."""
    ours, theirs = _rtrace_both(radiance, tmp_path, STACKED, UP_FROM_FLOOR, "-I+", "-ab", "0",
                                "-u-", *sampling)
    np.testing.assert_allclose(ours, theirs, rtol=1e-5)


@pytest.mark.oracle
def test_an_illums_pattern_shapes_only_its_light(radiance, tmp_path):
    """An eye ray through the window sees the glass and the sky (Radiance 9.169; pyrad gave
    26.06, three times its pattern); the floor's irradiance from the window has the pattern
    (26.25 in both)."""
    rays = b"0 0 0.5 0 0 1\n"
    ours, theirs = _rtrace_both(radiance, tmp_path, PATTERNED, rays,
                                "-ab", "0")
    assert theirs[0, 0] == pytest.approx(9.169, abs=1e-3)
    np.testing.assert_allclose(ours, theirs, rtol=1e-5)
    ours, theirs = _rtrace_both(radiance, tmp_path, PATTERNED,
                                UP_FROM_FLOOR, "-I+", "-ab", "0")
    assert theirs[0, 0] == pytest.approx(26.25, abs=0.01)
    np.testing.assert_allclose(ours, theirs, rtol=1e-5)


# two sphere lights over a void illum: the small one, halfway, hides the big one's centre
BEHIND_THE_WINDOW = """void light A 0 0 3 100 100 100
A sphere a 0 0 4 0 0 4 0.5
void light B 0 0 3 50 50 50
B sphere b 0 0 4 0 0 2.5 0.2
void illum ill 0 0 3 1 1 1
ill polygon window 0 0 12  -1 -1 1  -1 1 1  1 1 1  1 -1 1
"""


@pytest.mark.oracle
def test_a_shadow_ray_passing_an_illum_keeps_its_source(radiance, tmp_path):
    """A shadow ray aimed at A that passes the illum and meets B is stopped there, as
    Radiance's rayorigin keeps a transmitted ray's source (Radiance 5.006 at -ds 0; pyrad gave
    7.461, B's light seen by A's shadow ray)."""
    rays = b"0 0 0 0 0 1\n0.3 0 0 0 0 1\n0.1 0.1 0 0 0 1\n"
    ours, theirs = _rtrace_both(radiance, tmp_path, BEHIND_THE_WINDOW, rays, "-I+", "-ab", "0",
                                "-u-", "-ds", "0", "-dj", "0")
    assert theirs[0, 0] == pytest.approx(5.006, abs=1e-3)
    np.testing.assert_allclose(ours, theirs, rtol=1e-5)
