"""Issue 12 items 7, 13, 20, 21 and 26: scene files including scene files, and what
inline command pipelines carry.
"""

from __future__ import annotations

import shutil

import pytest

from conftest import run_pyrad

BALL = "void plastic p\n0\n0\n5 1 1 1 0 0\np sphere s\n0\n0\n4 0 0 0 1\n"


def one_error_line(result) -> str:
    text = result.stderr.decode()
    assert result.returncode == 1 and "Traceback" not in text, text
    lines = [line for line in text.splitlines() if "warning" not in line]
    assert len(lines) == 1, text
    return lines[0]


def test_file_including_itself_is_one_error_naming_the_line(tmp_path):
    (tmp_path / "self.rad").write_text(BALL + "!xform self.rad\n")
    line = one_error_line(run_pyrad("oconv", "self.rad", cwd=tmp_path))
    assert "self.rad:9:" in line and "includes itself" in line


def test_include_cycle_through_two_files_names_the_chain(tmp_path):
    (tmp_path / "a.rad").write_text(BALL + "!xform b.rad\n")
    (tmp_path / "b.rad").write_text("\n\n!xform -t 1 0 0 a.rad\n")
    line = one_error_line(run_pyrad("oconv", "a.rad", cwd=tmp_path))
    assert "b.rad:3:" in line and "a.rad -> b.rad -> a.rad" in line


def test_include_cycle_through_a_symbolic_link_is_found(tmp_path):
    (tmp_path / "a.rad").write_text("!xform link.rad\n")
    (tmp_path / "link.rad").symlink_to("a.rad")
    assert "includes itself" in one_error_line(run_pyrad("oconv", "a.rad", cwd=tmp_path))


def test_deep_legitimate_nesting_works_as_in_radiance(tmp_path, radiance):
    depth = 200
    for level in range(depth):
        (tmp_path / f"f{level}.rad").write_text(f"!xform -t 0 0 1 f{level + 1}.rad\n")
    (tmp_path / f"f{depth}.rad").write_text(BALL)
    result = run_pyrad("oconv", "f0.rad", cwd=tmp_path)
    assert result.returncode == 0, result.stderr.decode()[-500:]
    xformed = run_pyrad("xform", "f0.rad", cwd=tmp_path, check=True).stdout.decode()
    oracle = radiance.run("xform", "f0.rad", cwd=tmp_path).stdout.decode()
    ours = [w for w in xformed.split() if not w.startswith("#")]
    assert ours[-4:] == ["0", "0", str(depth), "1"]
    assert oracle.split()[-4:] == ours[-4:]


def test_too_deep_nesting_is_one_error_line(tmp_path):
    from pyrad.scene.include import MAX_DEPTH
    for level in range(MAX_DEPTH + 5):
        (tmp_path / f"f{level}.rad").write_text(f"!xform f{level + 1}.rad\n")
    (tmp_path / f"f{MAX_DEPTH + 5}.rad").write_text(BALL)
    assert "nested more than" in one_error_line(run_pyrad("oconv", "f0.rad", cwd=tmp_path))


def test_endless_binary_input_is_refused_at_once(tmp_path):
    result = run_pyrad("oconv", "/dev/zero", cwd=tmp_path)
    assert "binary data" in one_error_line(result)
    with open("/dev/zero", "rb") as zeros:
        head = zeros.read(4096)
    result = run_pyrad("oconv", "-", input=BALL.encode() + head, cwd=tmp_path)
    assert "NUL byte at byte" in one_error_line(result)


def test_allow_commands_reaches_nested_files(tmp_path):
    (tmp_path / "outer.rad").write_text("!xform inner.rad\n")
    (tmp_path / "inner.rad").write_text("!echo void plastic p 0 0 5 1 1 1 0 0\n" +
                                        "p sphere s\n0\n0\n4 0 0 0 1\n")
    result = run_pyrad("oconv", "--allow-commands", "outer.rad", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    refused = one_error_line(run_pyrad("oconv", "outer.rad", cwd=tmp_path))
    assert "use --allow-commands" in refused


def test_xform_names_itself_once(tmp_path):
    (tmp_path / "m.rad").write_text("!xform nothere.rad\n")
    line = one_error_line(run_pyrad("oconv", "m.rad", cwd=tmp_path))
    assert "xform: cannot find file \"nothere.rad\"" in line and "xform: xform" not in line
    line = one_error_line(run_pyrad("xform", "nothere.rad", cwd=tmp_path))
    assert line == "pyrad xform: error: cannot find file \"nothere.rad\""


@pytest.mark.skipif(shutil.which("sh") is None, reason="needs sh")
def test_pipeline_stages_pass_text_not_scenes(tmp_path):
    """`!echo ... | sh`: echo's output is a command for sh, not scene text (Radiance hands
    the whole line to sh)."""
    (tmp_path / "p.rad").write_text(
        "!echo 'echo void plastic p 0 0 5 1 1 1 0 0' | sh\n"
        "!echo 'p sphere s 0 0 4 0 0 0 1' | cat | xform -t 0 0 2\n")
    result = run_pyrad("oconv", "--allow-commands", "p.rad", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    (tmp_path / "p.oct").write_bytes(result.stdout)
    from pyrad.scene.compiled import load
    scene = load(tmp_path / "p.oct")
    assert [m.name for m in scene.modifiers] == ["p"]
    assert scene.sphere_center.tolist() == [[0.0, 0.0, 2.0]]
