"""Issue 12 item 1 (and 12): no text from the input ever becomes Python code.

The .cal compiler generates Python source; it used to paste definition names and file names
into a comment line, so a newline in a file name (or in a compiled scene's JSON) ran code. Each
test below puts a payload that would create the file PWNED into one place where a name reaches
the compiler or a compiled scene, and asserts PWNED never appears, and that the command either
works as with a plain name or stops with one error line.
"""

from __future__ import annotations

import pytest

from conftest import run_pyrad
from pyrad.cal import compiler
from pyrad.cal.context import CalContext
from scene_tamper import tamper, tamper_array

CODE = "__import__('pathlib').Path('PWNED').touch()"
# Everything Python's tokenizer (or a reader of messages) could take for the end of a line.
SEPARATORS = ["\n", "\r", "\r\n", "\x0c", "\u2028", "\u2029", "\x85", "\x0b"]
INJECTIONS = [f"x{sep}{CODE}{sep}#" for sep in SEPARATORS]
# Characters that are harmless in a file name but would break naive quoting.
ODD_NAMES = ["q'uote", 'dq"uote', "back\\slash", "hash#mark", "tri'''ple", "uni\u00e9code"]

CAL = "f = 0.5 + 0*Dx;\n"


def scene_text(cal_name: str) -> str:
    quoted = f'"{cal_name}"' if '"' not in cal_name else cal_name
    return (f"void brightfunc bf\n2 f {quoted}\n0\n0\n"
            "bf plastic red\n0\n0\n5 .7 .1 .1 0 0\n"
            "red sphere ball\n0\n0\n4 0 0 0 1\n")


def trace(tmp_path, scene_file: str = "s.oct", *options):
    return run_pyrad("rtrace", "-h", "-av", "1", "1", "1", "-ab", "0", *options, scene_file,
                     input=b"0 0 -5 0 0 1\n", cwd=tmp_path)


def compile_scene(tmp_path, rad_name: str = "s.rad", cal_name: str = "t.cal"):
    (tmp_path / cal_name).write_text(CAL)
    (tmp_path / rad_name).write_text(scene_text(cal_name))
    result = run_pyrad("oconv", rad_name, cwd=tmp_path)
    if result.returncode == 0:
        (tmp_path / "s.oct").write_bytes(result.stdout)
    return result


def assert_safe(tmp_path, *results) -> None:
    assert not (tmp_path / "PWNED").exists(), "input text ran as Python code"
    for result in results:
        text = result.stderr.decode()
        assert "Traceback" not in text
        if result.returncode != 0:
            errors = [line for line in text.splitlines() if "error" in line]
            assert len(errors) == 1 and text.count("\n") <= 2, text


def plain_value(tmp_path_factory) -> bytes:
    where = tmp_path_factory.mktemp("plain")
    compile_scene(where)
    return trace(where).stdout


# The compiler itself -----------------------------------------------------------------------------


@pytest.mark.parametrize("name", INJECTIONS + ODD_NAMES)
def test_generated_source_holds_no_file_name(tmp_path, monkeypatch, name):
    sources = []
    real_compile = compile

    def spy(source, filename, mode):
        sources.append((source, filename))
        return real_compile(source, filename, mode)

    monkeypatch.setattr(compiler, "compile", spy, raising=False)
    monkeypatch.chdir(tmp_path)
    ctx = CalContext(rayinit=False)
    ctx.load_text("g(x) = x * 2; u = g(Dx) + 1;", filename=name)
    assert float(ctx.value("u", {"Dx": 3.0})) == 7.0
    assert sources and all(name not in s and name not in f for s, f in sources)
    assert all(s.isascii() and f.isascii() for s, f in sources)
    assert not (tmp_path / "PWNED").exists()


# Names that reach oconv and the renderer ---------------------------------------------------------


@pytest.mark.parametrize("name", INJECTIONS + ODD_NAMES)
def test_cal_file_name_never_runs_as_code(tmp_path, tmp_path_factory, name):
    oconv = compile_scene(tmp_path, cal_name=name + ".cal")
    results = [oconv]
    if oconv.returncode == 0:
        results.append(trace(tmp_path))
        assert results[-1].returncode == 0
        assert results[-1].stdout == plain_value(tmp_path_factory)
    else:
        assert "control character" in oconv.stderr.decode()
    assert_safe(tmp_path, *results)


@pytest.mark.parametrize("name", INJECTIONS + ODD_NAMES)
def test_scene_file_name_never_runs_as_code(tmp_path, tmp_path_factory, name):
    oconv = compile_scene(tmp_path, rad_name=name + ".rad")
    results = [oconv]
    if oconv.returncode == 0:
        results.append(trace(tmp_path))
        assert results[-1].stdout == plain_value(tmp_path_factory)
    assert_safe(tmp_path, *results)


@pytest.mark.parametrize("name", INJECTIONS[:3] + ODD_NAMES[:2])
def test_genworm_function_file_name_never_runs_as_code(tmp_path, name):
    (tmp_path / name).write_text("px(t) = t; py(t) = 0; pz(t) = 0;\n")
    result = run_pyrad("genworm", "m", "w", "px(t)", "py(t)", "pz(t)", "0.1", "4", "-f", name,
                       cwd=tmp_path)
    assert_safe(tmp_path, result)
    assert result.returncode == 0 and b"cylinder" in result.stdout


# Compiled scenes are untrusted input -------------------------------------------------------------


def _set_modifier_field(field, value):
    return lambda meta: meta["modifiers"][0].__setitem__(field, value)


TAMPERED_METADATA = {
    "modifier file": _set_modifier_field("file", "s.rad\n" + CODE + "\n#"),
    "modifier name": _set_modifier_field("name", "bf\r" + CODE + "\r#"),
    "modifier string": _set_modifier_field("strings", ["f", "t.cal\u2028" + CODE]),
    "resolved path": _set_modifier_field("paths", {"1": "t.cal\n" + CODE}),
    "scene file list": lambda meta: meta.__setitem__("files", ["s.rad\n" + CODE + "\n#"]),
    "command line": lambda meta: meta.__setitem__("info", {"command": "oconv\n" + CODE}),
    "modifier index": lambda meta: meta["modifiers"][1].__setitem__("modifier", 7),
    "self reference": lambda meta: meta["modifiers"][1].__setitem__("modifier", 1),
    "alias index": _set_modifier_field("alias_of", -4),
    "nan reflectance": lambda meta: meta["modifiers"][1].__setitem__("reals",
                                                                     [float("nan")] * 5),
    "too few reals": lambda meta: meta["modifiers"][1].__setitem__("reals", [0.5]),
    "unknown type": _set_modifier_field("type", "__import__"),
    "bool as index": lambda meta: meta["modifiers"][1].__setitem__("modifier", True),
    "missing field": lambda meta: meta["modifiers"][0].pop("refs"),
    "extra field": _set_modifier_field("__class__", "x"),
    "negative shape": lambda meta: meta["arrays"]["sphere_radius"].__setitem__("shape", [-1]),
    "huge shape": lambda meta: meta["arrays"]["sphere_radius"].__setitem__("shape", [2**62]),
    "wrong shape": lambda meta: meta["arrays"]["sphere_center"].__setitem__("shape", [1, 2]),
    "negative offset": lambda meta: meta["arrays"]["sphere_radius"].__setitem__("offset", -8),
    "modifiers not a list": lambda meta: meta.__setitem__("modifiers", {"a": 1}),
    "metadata not a mapping": lambda meta: (meta.clear(), meta.setdefault("arrays", 3)),
    "nan bounds": lambda meta: meta.__setitem__("bounds", [[0, 0, 0], [float("nan"), 1, 1]]),
}

TAMPERED_ARRAYS = {
    "nan radius": ("sphere_radius", lambda a: a.fill(float("nan"))),
    "negative radius": ("sphere_radius", lambda a: a.fill(-1.0)),
    "infinite centre": ("sphere_center", lambda a: a.fill(float("inf"))),
    "modifier out of range": ("surface_modifier", lambda a: a.fill(99)),
    "modifier below void": ("surface_modifier", lambda a: a.fill(-5)),
    "surface type out of range": ("surface_type", lambda a: a.fill(300)),
    "file index out of range": ("surface_file", lambda a: a.fill(4)),
    "sphere row out of range": ("sphere_surface", lambda a: a.fill(12)),
    "control character in a name": ("surface_names", lambda a: a.fill(0x1B)),
}


@pytest.fixture(scope="module")
def good_scene(tmp_path_factory):
    where = tmp_path_factory.mktemp("good")
    assert compile_scene(where).returncode == 0
    return where / "s.oct"


@pytest.mark.parametrize("case", sorted(TAMPERED_METADATA))
def test_tampered_scene_metadata_is_one_error_line(tmp_path, good_scene, case):
    (tmp_path / "t.cal").write_text(CAL)
    tamper(good_scene, tmp_path / "s.oct", TAMPERED_METADATA[case])
    result = trace(tmp_path)
    assert_safe(tmp_path, result)
    assert result.returncode == 1 and b"s.oct" in result.stderr, result.stderr


@pytest.mark.parametrize("case", sorted(TAMPERED_ARRAYS))
def test_tampered_scene_arrays_are_one_error_line(tmp_path, good_scene, case):
    name, edit = TAMPERED_ARRAYS[case]
    tamper_array(good_scene, tmp_path / "s.oct", name, edit)
    result = trace(tmp_path)
    assert_safe(tmp_path, result)
    assert result.returncode == 1 and b"damaged compiled scene" in result.stderr, result.stderr


def test_tampered_scene_is_refused_by_rpict_too(tmp_path, good_scene):
    tamper(good_scene, tmp_path / "s.oct", TAMPERED_METADATA["modifier file"])
    result = run_pyrad("rpict", "-x", "8", "-y", "8", "-vp", "0", "0", "-5", "-vd", "0", "0",
                       "1", "s.oct", cwd=tmp_path)
    assert_safe(tmp_path, result)
    assert result.returncode == 1 and not result.stdout


def test_huge_geometry_compiles_and_loads(tmp_path):
    """Bounds may overflow to infinity (a sphere of radius 1e308): that is no damage."""
    (tmp_path / "big.rad").write_text("void plastic p\n0\n0\n5 .5 .5 .5 0 0\n"
                                      "p sphere big\n0\n0\n4 0 0 -1e308 1e308\n")
    result = run_pyrad("oconv", "big.rad", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    (tmp_path / "s.oct").write_bytes(result.stdout)
    assert trace(tmp_path).returncode == 0


def test_untampered_copy_loads(tmp_path, good_scene):
    """The tampering helper itself keeps a scene loadable when nothing is changed."""
    (tmp_path / "t.cal").write_text(CAL)
    tamper(good_scene, tmp_path / "s.oct", lambda meta: None)
    result = trace(tmp_path)
    assert result.returncode == 0, result.stderr


# Item 22: names are printed escaped ---------------------------------------------------------------


def test_terminal_escapes_in_names_are_printed_escaped(tmp_path):
    evil = "\x1b]0;owned\x07\x1b[2J"
    (tmp_path / "e.rad").write_text(f"{evil} sphere ball\n0\n0\n4 0 0 0 1\n")
    error = run_pyrad("oconv", "e.rad", cwd=tmp_path)
    (tmp_path / "w.rad").write_text(f"void plastic p\n0\n0\n5 1 1 1 0 0\n"
                                    f"p polygon {evil}\n0\n0\n9 0 0 0 1 1 1 2 2 2\n")
    warning = run_pyrad("oconv", "w.rad", cwd=tmp_path)
    for result in (error, warning):
        assert b"\x1b" not in result.stderr and b"\x07" not in result.stderr
    assert b"\\x1b]0;owned\\x07\\x1b[2J" in error.stderr
    assert error.stderr.count(b"\n") == 1


def assert_renders_or_one_line(tmp_path, name: str) -> None:
    """s.rad through oconv and rtrace: a harmless name renders, any other fails with one line;
    no code runs either way."""
    oconv = run_pyrad("oconv", "s.rad", cwd=tmp_path)
    results = [oconv]
    if oconv.returncode == 0:
        (tmp_path / "s.oct").write_bytes(oconv.stdout)
        results.append(trace(tmp_path))
    if name in ODD_NAMES:           # harmless names: the scene must render
        assert len(results) == 2 and results[1].returncode == 0, results[-1].stderr
    assert_safe(tmp_path, *results)


@pytest.mark.parametrize("name", INJECTIONS[:3] + ODD_NAMES[:3])
def test_probe_sequence_names_never_run_as_code(tmp_path, name):
    """probeseq's sequence file, the pictures it names and its mapping .cal reach the .cal
    compiler and the readers only as data: the scene renders, or fails with one line."""
    import shlex

    import numpy as np

    from pyrad.image import write_picture
    write_picture(tmp_path / "p.hdr", np.full((4, 4, 3), 0.5, np.float32))
    picture = name + ".hdr"
    (tmp_path / picture).write_bytes((tmp_path / "p.hdr").read_bytes())
    quoted_picture = shlex.quote(picture)
    (tmp_path / (name + ".seq")).write_text(f"0 0 0 p.hdr\n1 0 0 {quoted_picture}\n")
    (tmp_path / (name + ".cal")).write_text("uu = .5; vv = .5;\n")
    sequence = f'"{name}.seq"' if '"' not in name else f"{name}.seq"
    cal = f'"{name}.cal"' if '"' not in name else f"{name}.cal"
    (tmp_path / "s.rad").write_text(
        f"void probeseq env\n7 red green blue {sequence} {cal} uu vv\n0\n1 1\n"
        "env glow g 0 0 4 1 1 1 0\ng source sky 0 0 4 0 0 1 360\n")
    assert_renders_or_one_line(tmp_path, name)


@pytest.mark.parametrize("name", INJECTIONS[:3] + ODD_NAMES[:3])
def test_probe_source_strength_file_names_never_run_as_code(tmp_path, name):
    """probesource's strength file (mksource's output for a sequence) is read as data only:
    the scene renders, or fails with one line."""
    (tmp_path / (name + ".txt")).write_text("0 0 0 1 1 1\n1 0 0 0.5 0.5 0.5\n")
    strength = f'"{name}.txt"' if '"' not in name else f"{name}.txt"
    (tmp_path / "s.rad").write_text(
        f"void probesource sun_strength\n1 {strength}\n0\n3 0 0 1\n"
        "sun_strength light sun_light 0 0 3 1 1 1\nsun_light source sun 0 0 4 0 0 1 1\n")
    assert_renders_or_one_line(tmp_path, name)
