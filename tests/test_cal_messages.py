"""Issue 12 items 15, 16, 17 and 24: what .cal errors and warnings say."""

from __future__ import annotations

import pytest

from conftest import run_pyrad

SCENE = ("void brightfunc bf\n2 {var} {cal}\n0\n0\nbf plastic red\n0\n0\n5 .7 .1 .1 0 0\n"
         "red sphere ball\n0\n0\n4 0 0 0 1\n")


def trace(tmp_path, cal_text: str, var: str, direction="0 1 0"):
    (tmp_path / "f.cal").write_text(cal_text)
    (tmp_path / "s.rad").write_text(SCENE.format(var=var, cal="f.cal"))
    oconv = run_pyrad("oconv", "s.rad", cwd=tmp_path, check=True)
    (tmp_path / "s.oct").write_bytes(oconv.stdout)
    return run_pyrad("rtrace", "-h", "-av", "1", "1", "1", "s.oct",
                     input=f"0 -5 0 {direction}\n".encode(), cwd=tmp_path)


def errors(result) -> list[str]:
    return [line for line in result.stderr.decode().splitlines() if "error" in line]


def test_recursion_names_the_cal_file_and_the_function(tmp_path):
    result = trace(tmp_path, "u = 1;\nloop(x) = loop(x + 1) + 1;\ng = loop(Dx);\n", "g")
    [line] = errors(result)
    assert "f.cal:2:" in line and "recursion too deep in function loop" in line
    assert "sarg" not in line and "Traceback" not in result.stderr.decode()


def test_constant_division_by_zero_says_so(tmp_path):
    (tmp_path / "f.cal").write_text("f = 1/0;\n")
    (tmp_path / "s.rad").write_text(SCENE.format(var="f", cal="f.cal"))
    (tmp_path / "s.oct").write_bytes(run_pyrad("oconv", "s.rad", cwd=tmp_path,
                                               check=True).stdout)
    result = run_pyrad("rtrace", "-h", "s.oct", input=b"0 -5 0 0 1 0\n", cwd=tmp_path)
    [line] = errors(result)
    assert "f.cal:1:" in line and "division by zero" in line


def test_division_by_zero_per_ray_warns_once_naming_the_definition(tmp_path, radiance):
    result = trace(tmp_path, "h = 1/Dx + 0.5;\n", "h")
    warnings = [w for w in result.stderr.decode().splitlines() if "division by zero" in w]
    assert warnings == ["pyrad: warning: f.cal:1: h: division by zero (the value is 0, as in "
                        "Radiance)"]
    # Radiance warns too, and gives the same value (1/0 is 0)
    oracle = radiance.run("rtrace", "-h", "-av", "1", "1", "1", "s.oct", cwd=tmp_path,
                          input=b"0 -5 0 0 1 0\n", check=False)
    if oracle.returncode == 0:
        assert b"Division by zero" in oracle.stderr


def test_redefinitions_warn_as_calcomp_does(tmp_path):
    result = trace(tmp_path, "k = 2;\nk = 2;\nk = 3;\nc : 1;\nc : 2;\nmax(a, b) = a;\n"
                   "g = k;\n", "g")
    lines = result.stderr.decode().splitlines()
    assert "pyrad: warning: f.cal:3: k: redefined" in lines
    assert "pyrad: warning: f.cal:2: k: redefined" not in lines     # same definition
    assert "pyrad: warning: f.cal:5: c: redefined constant expression" in lines
    assert "pyrad: warning: f.cal:6: max: definition hides library function" in lines
    assert result.returncode == 0


def test_shipped_cal_files_load_without_warnings(tmp_path):
    for cal, var in (("skybright.cal", "skybright"), ("angmap.cal", "u")):
        (tmp_path / "s.rad").write_text(SCENE.format(var=var, cal=cal))
        result = run_pyrad("oconv", "s.rad", cwd=tmp_path, check=True)
        assert b"redefined" not in result.stderr and b"hides" not in result.stderr


@pytest.mark.parametrize("args, label", [
    (["cos(2*PI*t", "sin(t)", "0", ".1", "10"], "x(t)"),
    (["t", "t", "nosuch(t)", ".1", "10"], "z(t)"),
])
def test_genworm_errors_name_the_scene_line(tmp_path, args, label):
    quoted = " ".join(f"'{a}'" for a in args)
    (tmp_path / "w.rad").write_text(f"void plastic p\n0\n0\n5 1 1 1 0 0\n\n"
                                    f"!genworm p w {quoted}\n")
    result = run_pyrad("oconv", "w.rad", cwd=tmp_path)
    [line] = errors(result)
    assert "w.rad:6:" in line and f"<genworm {label}>" in line
    assert "<genworm>:1" not in line
    assert b"redefined" not in result.stderr
