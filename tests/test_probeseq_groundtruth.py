"""The probe-sequence ground truth (scenes/probeseq/make_dataset.py) at its quick settings:
its probes hold what the scene holds (orientation against angmap.cal and mirrorball.cal read by
pyrad's own colorpict, irradiance against pyrad rtrace -I+ at the probe's position), its
measure is radcompare's, and the errors of the objects lit by probes against the objects in the
real yard come in the order issue 15 asks for."""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest

from conftest import SCENES
import picture_compare

DATASET_SCRIPT = SCENES / "probeseq" / "make_dataset.py"


def _load_dataset_module():
    spec = importlib.util.spec_from_file_location("probeseq_make_dataset", DATASET_SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module          # dataclasses look their module up by name
    spec.loader.exec_module(module)
    return module


md = _load_dataset_module()


@pytest.fixture(scope="module")
def probes(tmp_path_factory):
    """The quick dataset's probes (81 a path, 64x64; 20 s or more)."""
    out = tmp_path_factory.mktemp("probeseq")
    md.oconv([md.HERE / "yard.rad"], out / "yard.oct")
    md.make_probes(out, md.QUICK)
    return out


@pytest.fixture(scope="module")
def two_probes(tmp_path_factory):
    """An angular-map probe and a mirror ball (64x64) at a straight-path position that sees
    the whole sun (index 0) and at one that sees none of it (index 1): (directory,
    positions)."""
    out = tmp_path_factory.mktemp("probeseq_two")
    md.oconv([md.HERE / "yard.rad"], out / "yard.oct")
    candidates = md.straight_path(41)
    fraction = md.sun_seen(out / "yard.oct", candidates).mean(axis=1)
    positions = candidates[[int(np.argmax(fraction == 1.0)), int(np.argmax(fraction == 0.0))]]
    assert (md.sun_seen(out / "yard.oct", positions).mean(axis=1) == [1.0, 0.0]).all()
    md.make_angular_probes(out, "straight", positions, 64)
    md.make_mirror_probes(out, positions, 64)
    return out, positions


def test_the_measure_is_radcompares():
    rng = np.random.default_rng(4)
    reference = rng.uniform(0, 2, (16, 16, 3))
    test = reference * rng.uniform(0.5, 1.5, (16, 16, 3))
    test[0, 0] = 0.0                                       # the floored denominator
    assert np.allclose(md.relative_differences(reference, test),
                       picture_compare.relative_differences(reference, test), rtol=1e-12)


def test_solid_angles_of_both_probe_layouts_cover_the_sphere():
    for pixels in (md.angmap_pixels, md.mirrorball_pixels):
        direction, solid_angle = pixels(256)
        assert solid_angle.sum() == pytest.approx(4 * np.pi, rel=0.01)
        inside = solid_angle > 0
        assert np.allclose(np.linalg.norm(direction[inside], axis=1), 1.0)


def test_pixel_directions_invert_the_mapping_cal_files():
    """angmap_pixels / mirrorball_pixels give each pixel's direction; the .cal formulas in
    numpy (angmap_uv, mirrorball_uv) must send it back to the pixel's centre."""
    for pixels, to_uv in ((md.angmap_pixels, md.angmap_uv),
                          (md.mirrorball_pixels, lambda d: md.mirrorball_uv(d)[:2])):
        direction, solid_angle = pixels(64)
        rows, columns = np.nonzero(solid_angle > 0)
        u, v = to_uv(direction[rows, columns])
        assert np.allclose(u, (columns + 0.5) / 64, atol=1e-6)
        assert np.allclose(v, 1 - (rows + 0.5) / 64, atol=1e-6)


def test_probes_see_the_sun_where_it_is_and_not_in_its_mirror_images(two_probes):
    """pyrad's colorpict reading a probe through angmap.cal (and a mirror ball through
    mirrorball.cal) in the sun's direction finds the sun; mirrored in x or in y, the sky or
    ground (radiance about 1): a probe flipped the wrong way round would swap them."""
    lines = md.check_orientation(*two_probes)
    for line in lines[2:]:
        sun, x_mirrored, y_mirrored = map(float, line.split()[1:])
        # a 4-degree sun in 5.6-degree pixels: its mean over a pixel is about L omega / Omega
        assert sun > 0.1 * md.SUN_RADIANCE, line
        assert max(x_mirrored, y_mirrored) < 3.0, line


def test_probe_irradiance_matches_the_scenes_own(two_probes):
    """Integrating a probe with cosine weights over a hemisphere gives pyrad rtrace -I+'s
    irradiance at its position, for a probe in the sun and one in a slat's shadow (neither in
    a penumbra, where rtrace's one jittered shadow ray a repeat is itself uncertain). The limit:
    rtrace's 32768 hemisphere samples are within about 0.5 %, the probe's 64x64 pixels,
    each a mean over 5.6 degrees, within 1.5 % (the dataset's checks at 64 and 256 pixels:
    0.0-1.5 %); 3 % holds both with room."""
    from pyrad.image import read_picture
    out, positions = two_probes
    normals = np.array([[0, 0, 1.0], [0, -1.0, 0], md.SUN_DIRECTION])
    points = np.repeat(positions, len(normals), axis=0)
    truth = md.rtrace_irradiance(out / "yard.oct", points, np.tile(normals, (2, 1)),
                                 md.QUICK).reshape(2, len(normals), 3)
    for k in (0, 1):
        rgb = read_picture(out / f"straight/probe_{k:03d}.hdr")[0]
        got = np.array([md.irradiance(rgb, normal) for normal in normals])
        assert got == pytest.approx(truth[k], rel=0.03), f"probe at {positions[k]}"
    assert truth[0, 2, 1] > 4 * truth[1, 2, 1]        # the sun is most of the lit probe's


@pytest.mark.slow
def test_errors_against_the_ground_truth_come_in_order(probes):
    """Issue 15's 'must show', on the quick dataset (256x256 renders, -ad 128 -as 64, -u-:
    deterministic): projection < nearest < single probe on both paths, projection at least
    2x lower than the single probe, and on the mirror-ball captures (R = 0.15 m, three times
    the 0.05 m spacing) reprojection below projection. Measured (2026-12-19): straight
    0.92 / 0.50 / 0.16, bent 0.91 / 0.49 / 0.18, mirror projection 0.33, reprojection 0.19.
    Two seeds of the projection render differ by 0.08; the smallest gap, reprojection against
    projection, is 0.14, and the same order held at three other sizes and sample counts
    (README, "Probe sequences: the ground truth"). The mksource variants are rendered too and
    not checked here: with 64x64 probes their sun is a 10.9-degree source and they are no
    better than projection (0.167 and 0.196 against 0.163 and 0.185); bench_probeseq.py
    measures them where the probes are 256x256."""
    results = {name: rms for name, (rms, _) in md.measure(probes, md.QUICK, log=lambda _: None)
               .items()}
    for path in ("straight", "bent"):
        single, nearest, projection = (results[f"{path}_{m}"]
                                       for m in ("single", "nearest", "projection"))
        assert projection < nearest < single, (path, results)
        assert 2 * projection <= single, (path, results)
    assert results["mirror_reprojection"] < results["mirror_projection"], results
