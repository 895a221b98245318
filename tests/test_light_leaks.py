"""No light through a closed room's walls (issue 14, item 4).

A genbox -i room with a distant source outside (below it): with the source jittered (-dj .9)
some shadow rays leave a wall at a grazing angle toward it; pyrad lost them in the tracer's
retry (tests/test_trace.py) and they saw the source through the floor (73 of 3000 rays in the
issue's scene, 13 here), where Radiance's see nothing.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_pyrad

ROOM = """void light sun 0 0 3 2.5e4 2.5e4 2.5e4
sun source s 0 0 4 0 0 -1 1
void plastic wall 0 0 5 .5 .5 .5 0 0
"""


def _rays(n: int = 3000) -> bytes:
    rng = np.random.default_rng(1)
    dirs = rng.normal(size=(n, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    origins = np.array([2, 1.5, 1.25]) + rng.uniform(-1, 1, (n, 3)) * [1.5, 1, 1]
    return "".join(" ".join(f"{v:.6f}" for v in row) + "\n"
                   for row in np.hstack([origins, dirs])).encode()


@pytest.mark.oracle
@pytest.mark.parametrize("jitter", ["0.9", "0"])
def test_jittered_distant_source_does_not_leak_into_closed_room(radiance, tmp_path, jitter):
    box = radiance.run("genbox", "wall", "room", "4", "3", "2.5", "-i").stdout.decode()
    (tmp_path / "room.rad").write_text(ROOM + box)
    (tmp_path / "r.oct").write_bytes(radiance.run("oconv", "room.rad", cwd=tmp_path).stdout)
    (tmp_path / "p.oct").write_bytes(run_pyrad("oconv", "room.rad", cwd=tmp_path,
                                               check=True).stdout)
    rays = _rays()
    options = ["-h", "-ov", "-ab", "0", "-dj", jitter, "-u-"]
    theirs = np.array(radiance.run("rtrace", *options, "r.oct", input=rays,
                                   cwd=tmp_path).stdout.split(), float)
    ours = np.array(run_pyrad("rtrace", *options, "p.oct", input=rays, cwd=tmp_path,
                              check=True).stdout.split(), float)
    assert len(ours) == len(theirs) == 9000
    assert (theirs == 0).all()
    assert (ours == 0).all(), f"{(ours.reshape(-1, 3)[:, 0] > 0).sum()} rays see the sun"
