"""Issue 12's fuzz tests: mutated inputs through whole commands, not only the scene reader.

Each case mutates one valid input (a scene, a .cal file, a picture, an ambient file or a
compiled scene) with a seeded generator, so every run tries the same cases and a failure
names its seed. The commands run in this process (pyrad.cli.run_command, what the console
script calls), so an exception that is not a PyradError fails the test with its traceback,
and each case costs milliseconds. Every case must end in success or one error line; a
failed render must leave no picture behind and a failed oconv no output; a successful
render's picture must be finite.

Cases per CI run: scenes 600 (oconv; a quarter of the compiled ones rendered), .cal files
400, pictures 500 (pfilt, pvalue, pflip), ambient files 200, compiled scenes 400: 2100 in
all. The default suite runs the first quarter of each (~15 s on two cores); the rest are
marked slow, which CI runs too (.ci/run).
"""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest

from pyrad.cli import run_command
from pyrad.image import read_picture, write_picture

JUNK = ["nan", "inf", "-inf", "1e999", "-1", "0", "999999999", "1e308", "-1e308", '"', "'",
        "!", "!xform self.rad", "{", "}", ";", "(", ")", "void", "alias", "\x00", "\x1b[2J",
        "\u2028", "$1", "$99", "A1", "arg(99)", "1/0", "-", "#", "inherit", "3", "9", "12",
        "ball", "red", "t.cal", "p.hdr", ".", "\n", "  ", "2^999", "f(", "if(1,2)",
        "select(9,1)", "e(x)=e(x);", "Dx/0"]

CAL = """{ a small function file with every construct the compiler folds or calls }
k : 2;
f(x) = if(x - .5, x * k, x / k) + select(1, .1, .2);
g = f(Dx) * noise3(Px, Py, Pz) + A1;
h(x) = if(x, h(x - 1) + 1, 0);
u = h(3) / 10 + erf(Dy) * .1;
"""

SCENE = """# a scene using patterns, a .cal file, a picture and most surface kinds
void brightfunc bf
2 g t.cal
0
1 .5
bf plastic red
0
0
5 .7 .2 .2 .05 .02
void colorpict pic
7 red green blue p.hdr . Px Pz
0
0
pic plastic painted
0
0
5 .5 .5 .5 0 0
void light lamp
0
0
3 10 10 10
red sphere ball
0
0
4 0 0 0 1
painted polygon floor
0
0
12 -3 -3 -1  3 -3 -1  3 3 -1  -3 3 -1
red cone tip
0
0
8 0 0 1  0 0 2  .5 0
painted ring disk
0
0
8 0 2 0  0 -1 0  0 .5
lamp sphere bulb
0
0
4 0 -1 2 .2
red alias red2 red
red2 cylinder rod
0
0
7 1 1 -1  1 1 1  .1
"""

def seeds(count: int) -> list:
    """``count`` seeds: the first quarter in the default suite, the rest marked slow."""
    quick = count // 4
    return [seed if seed < quick else pytest.param(seed, marks=pytest.mark.slow)
            for seed in range(count)]


VIEW = ["-vp", "0", "-4", "0", "-vd", "0", "1", "0", "-vh", "50", "-vv", "50"]


# Mutations ----------------------------------------------------------------------------------------


def mutate_text(rng: random.Random, text: str) -> str:
    """One to three edits at word level: delete, duplicate, replace, insert, truncate."""
    for _ in range(rng.randint(1, 3)):
        words = text.split(" ") if rng.random() < 0.5 else text.split("\n")
        joiner = " " if len(words) > 1 and " " in text and rng.random() < 0.5 else "\n"
        words = text.split(joiner)
        k = rng.randrange(len(words))
        op = rng.randrange(6)
        if op == 0:
            del words[k]
        elif op == 1:
            words.insert(k, words[k])
        elif op == 2:
            words[k] = rng.choice(JUNK)
        elif op == 3:
            words.insert(k, rng.choice(JUNK))
        elif op == 4:
            return joiner.join(words)[:rng.randrange(len(text) + 1)]
        else:
            i = rng.randrange(len(words))
            words[k], words[i] = words[i], words[k]
        text = joiner.join(words)
    return text


def mutate_bytes(rng: random.Random, data: bytes, start: int = 0) -> bytes:
    """Flip bits, overwrite, insert, duplicate or truncate, at or after ``start``."""
    data = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        if len(data) <= start + 1:
            break
        at = rng.randrange(start, len(data))
        op = rng.randrange(5)
        if op == 0:
            data[at] ^= 1 << rng.randrange(8)
        elif op == 1:
            data[at] = rng.choice([0, 255, 10, 0x80, 0x7F])
        elif op == 2:
            data[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
        elif op == 3:
            end = min(len(data), at + rng.randint(1, 64))
            data[at:at] = data[at:end]
        else:
            del data[at:]
    return bytes(data)


# Running commands ---------------------------------------------------------------------------------


def run(capfd, command: str, *args) -> tuple[int, bytes]:
    """Run a command in this process: (status, its standard output); one error line."""
    status = run_command(command, [str(a) for a in args])
    out, err = capfd.readouterr()
    check_messages(command, status, err)
    return status, out


def check_messages(command: str, status: int, err: bytes) -> None:
    text = err.decode("utf-8", "replace")
    assert "Traceback" not in text, text
    if status != 0:
        errors = [line for line in text.splitlines() if line.startswith(f"pyrad {command}:")]
        assert len(errors) == 1, text


def render(capfd, where: Path, scene: Path, *options) -> int:
    """rpict to a named picture: on failure no picture, on success a finite one."""
    picture = where / "out.hdr"
    if picture.exists():
        picture.unlink()
    status, _ = run(capfd, "rpict", "-x", "4", "-y", "4", "-ps", "1", *VIEW, *options,
                    "-o", picture, scene)
    if status == 0:
        assert np.isfinite(read_picture(picture)[0]).all()
    else:
        assert not picture.exists()
        assert not list(where.glob(".out.hdr*"))
    return status


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    where = tmp_path_factory.mktemp("fuzz_base")
    (where / "t.cal").write_text(CAL)
    (where / "s.rad").write_text(SCENE)
    rng = np.random.default_rng(0)
    write_picture(where / "p.hdr", rng.random((6, 5, 3)).astype(np.float32) * 4)
    return where


def compile_to(capfd, where: Path, rad: str = "s.rad") -> tuple[int, Path]:
    """oconv into s.oct; a failed oconv writes nothing."""
    status, out = run(capfd, "oconv", rad)
    target = where / "s.oct"
    if status == 0:
        target.write_bytes(out)
    else:
        assert out == b""
    return status, target


# The cases ----------------------------------------------------------------------------------------


@pytest.fixture
def work(tmp_path, base, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in ("t.cal", "s.rad", "p.hdr"):
        (tmp_path / name).write_bytes((base / name).read_bytes())
    return tmp_path


@pytest.mark.parametrize("seed", seeds(600))
def test_mutated_scene(work, capfdbinary, seed):
    rng = random.Random(seed)
    (work / "s.rad").write_text(mutate_text(rng, SCENE), encoding="utf-8",
                                errors="surrogateescape")
    status, scene = compile_to(capfdbinary, work)
    if status == 0 and seed % 4 == 0:           # a quarter rendered: rpict reads it all
        render(capfdbinary, work, scene, "-av", ".5", ".5", ".5")


@pytest.mark.parametrize("seed", seeds(400))
def test_mutated_cal_file(work, capfdbinary, seed):
    rng = random.Random(1000 + seed)
    (work / "t.cal").write_text(mutate_text(rng, CAL), encoding="utf-8",
                                errors="surrogateescape")
    status, scene = compile_to(capfdbinary, work)
    if status == 0:
        render(capfdbinary, work, scene)


@pytest.fixture(scope="module")
def picture_bytes(base):
    return (base / "p.hdr").read_bytes()


@pytest.mark.parametrize("seed", seeds(500))
def test_mutated_picture(work, capfdbinary, picture_bytes, seed):
    rng = random.Random(2000 + seed)
    damaged = mutate_bytes(rng, picture_bytes, start=0 if seed % 5 == 0 else 10)
    (work / "d.hdr").write_bytes(damaged)
    for command, args in (("pfilt", ["-x", "3", "-y", "3", "d.hdr"]),
                          ("pvalue", ["-h", "-H", "d.hdr"]) if seed % 2 else
                          ("pflip", ["-h", "d.hdr"])):
        run(capfdbinary, command, *args)


@pytest.fixture(scope="module")
def ambient_base(tmp_path_factory):
    """A scene and the ambient file its render wrote (made once)."""
    where = tmp_path_factory.mktemp("fuzz_ambient")
    (where / "a.rad").write_text("void plastic grey\n0\n0\n5 .5 .5 .5 0 0\n"
                                 "grey sphere ball\n0\n0\n4 0 0 0 1\n"
                                 "grey polygon floor\n0\n0\n12 -3 -3 -1  3 -3 -1  3 3 -1  "
                                 "-3 3 -1\nvoid glow sky\n0\n0\n4 1 1 1 0\n"
                                 "sky source s\n0\n0\n4 0 0 1 180\n")
    import subprocess
    import sys
    oct_bytes = subprocess.run([sys.executable, "-m", "pyrad", "oconv", "a.rad"], cwd=where,
                               capture_output=True, check=True).stdout
    (where / "a.oct").write_bytes(oct_bytes)
    subprocess.run([sys.executable, "-m", "pyrad", "rpict", "-x", "8", "-y", "8", "-ab", "1",
                    "-ad", "64", "-af", "a.amb", *VIEW, "-o", "x.hdr", "a.oct"], cwd=where,
                   capture_output=True, check=True)
    return where


@pytest.mark.parametrize("seed", seeds(200))
def test_mutated_ambient_file(work, capfdbinary, ambient_base, seed):
    rng = random.Random(3000 + seed)
    data = (ambient_base / "a.amb").read_bytes()
    header_end = data.find(b"\n\n") + 2
    start = 0 if seed % 4 == 0 else header_end
    (work / "a.amb").write_bytes(mutate_bytes(rng, data, start=start))
    (work / "a.oct").write_bytes((ambient_base / "a.oct").read_bytes())
    render(capfdbinary, work, work / "a.oct", "-ab", "1", "-ad", "64", "-af", "a.amb")


@pytest.fixture(scope="module")
def compiled_base(base):
    import subprocess
    import sys
    result = subprocess.run([sys.executable, "-m", "pyrad", "oconv", str(base / "s.rad")],
                            cwd=base, capture_output=True, check=True)
    return result.stdout


@pytest.mark.parametrize("seed", seeds(400))
def test_mutated_compiled_scene(work, capfdbinary, compiled_base, seed):
    rng = random.Random(4000 + seed)
    line_start = compiled_base.index(b"PYRAD_SCENE ", compiled_base.index(b"\n\n"))
    head_end = compiled_base.index(b"\n", line_start) + 1
    if seed % 2:        # the JSON metadata, as text: values, names, indices
        meta_len = int(compiled_base[line_start:head_end].split(b"META_BYTES=")[1])
        meta = compiled_base[head_end:head_end + meta_len].decode()
        text = mutate_text(rng, meta.replace(",", ", ")).encode("utf-8", "surrogateescape")
        header = compiled_base[:line_start] + \
            f"PYRAD_SCENE FORMAT_VERSION=2 META_BYTES={len(text)}\n".encode()
        data_start = -(-(head_end + meta_len) // 64) * 64
        head = header + text
        damaged = head + b"\0" * (-len(head) % 64) + compiled_base[data_start:]
    else:               # anywhere, the arrays included
        damaged = mutate_bytes(rng, compiled_base, start=rng.choice([0, head_end, 2048]))
    (work / "s.oct").write_bytes(damaged)
    render(capfdbinary, work, work / "s.oct", "-av", ".5", ".5", ".5")
