"""Every command's -help, and the options it says it rejects, follow the texts themselves.

Each HELP ends with a paragraph "Not supported (rejected with a message): ITEM, ITEM, ..."
where an item is an option with its Radiance metavariables and an explanation in parentheses,
e.g. "-pm frac (motion blur, when non-zero)". The tests parse that paragraph, so adding an item
to a HELP adds a test: the option, with '1' for each metavariable, must fail with exit status
1 or 2 and a message naming it (not a complaint about a missing or malformed value). A sample
of supported options per command must be accepted, i.e. not reported as unknown/unsupported.

Commands run in-process (pyrad.cli.run_command) with the standard input at /dev/null; inputs
they would read are missing files, so each run stops right after the options are parsed.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from pyrad import diagnostics
from pyrad.cli import COMMANDS, available_commands, run_command

NOT_SUPPORTED = "Not supported (rejected with a message):"
MISSING = "/nonexistent/pyrad-test-help/input"

# Words a command needs before any option (generators take their arguments first).
PREFIX = {
    "genbox": ["m", "n", "1", "1", "1"],
    "genworm": ["m", "n", "0", "0", "t", "0.1", "4"],
    "gensky": ["3", "21", "12"],
}
# Items whose rejection needs other words than "OPTION 1 1 ...".
REJECTION_ARGS = {
    ("genbox", "-s"): ["m", "n", "1", "1", "1", "-r", "0.1", "-n", "4", "-s"],
    ("ximage", "-e"): ["-e", "human"],
    ("falsecolor", "-pal"): ["-pal", "tbo"],
    ("falsecolor", "-s"): ["-s", "auto"],
}
# Messages that mean the option was not even read properly (so its rejection is untested).
VALUE_COMPLAINTS = ("needs a value", "needs 2 values", "needs 3 values", "needs 4 values",
                    "needs 8 values", "expects a number", "expects an integer")
# Messages that mean an option was refused.
REFUSALS = ("unknown option", "not supported", "unexpected argument", "command line error",
            "bad option")

# option named in the HELP -> a command line that uses it (inputs missing on purpose)
SUPPORTED = {
    "oconv": [("-f", ["-f", MISSING]), ("-w", ["-w", MISSING]), ("-n", ["-n", "6", MISSING]),
              ("-r", ["-r", "1024", MISSING]), ("-b", ["-b", "0", "0", "0", "9", MISSING]),
              ("-i", ["-i", MISSING, MISSING]), ("--allow-commands", ["--allow-commands",
                                                                      MISSING])],
    "rpict": [("-x", ["-x", "64", "-y", "48", MISSING]), ("-vt", ["-vta", "-vh", "180", MISSING]),
              ("-vf", ["-vp", "1", "2", "3", "-vd", "0", "1", "0", "-vu", "0", "0", "1", MISSING]),
              ("-ab", ["-ab", "1", "-aa", "0.1", "-ad", "64", "-as", "16", "-ar", "32", MISSING]),
              ("-ps", ["-ps", "1", "-pt", "0.1", "-pj", "0", "-pa", "0", MISSING]),
              ("-dj", ["-dj", "0.5", "-dv-", "-bv+", "-i", "-u+", MISSING]),
              ("-pm", ["-pm", "0", "-pd", "0", "-pRGB", MISSING]),
              ("-lr", ["-lr", "4", "-lw", "0.01", "-ss", "0", "-st", "0.1", "-t", "5", MISSING]),
              ("-ae", ["-ae", "m", "-ai", "n", "-av", "1", "1", "1", "-aw", "2", MISSING]),
              ("--diffuse-preview", ["-ab", "1", "--diffuse-preview", "sh", MISSING])],
    "rtrace": [("-oSPEC", ["-ovodnNpLlsmM~", MISSING]), ("-f", ["-fad", MISSING]),
               ("-h", ["-h-", "-ld+", "-I+", MISSING]), ("-x", ["-x", "4", "-y", "2", MISSING]),
               ("-n", ["-n", "2", "-pRGB", "-w-", MISSING]),
               ("-ab", ["-ab", "1", "-ad", "64", "-dt", "0.1", "-dc", "0.5", MISSING]),
               ("--diffuse-preview", ["--diffuse-preview", "voronoi", MISSING])],
    "pfilt": [("-x", ["-x", "/2", "-y", "/2", MISSING]), ("-e", ["-e", "+1", "-er", "2", MISSING]),
              ("-1", ["-1", MISSING]), ("-r", ["-r", "0.6", "-m", "0.25", MISSING]),
              ("-n", ["-h", "50", "-n", "6", "-s", "0.001", "-2", MISSING]),
              ("-p", ["-p", "1", "-c", "-a", "-b", MISSING])],
    "getinfo": [("-d", ["-d", MISSING]), ("+d", ["+d", MISSING]), ("-a", ["-a", "X=1"]),
                ("-", ["-"])],
    "pflip": [("-h", ["-h", MISSING]), ("-v", ["-v", MISSING]), ("-c", ["-c", "-h", MISSING])],
    "pvalue": [("-h", ["-h", "-H", MISSING]), ("-o", ["-o", "-u", MISSING]),
               ("-e", ["-e", "+1", "+e", "2", MISSING]), ("-g", ["-g", "2.2", MISSING]),
               ("-b", ["-b", "-d", MISSING]), ("-pR", ["-pR", MISSING]),
               ("-R", ["-R", "-df", MISSING]), ("-di", ["-di", MISSING]),
               ("-r", ["-r", "-y", "4", "+x", "4", MISSING])],
    "ra_png": [("-e", ["-e", "+1", MISSING]), ("-g", ["-g", "2.2", MISSING]),
               ("-r", ["-r", MISSING])],
    "ra_tiff": [("-e", ["-e", "-1", MISSING]), ("-g", ["-g", "1.8", MISSING]),
                ("-r", ["-r", MISSING])],
    "ra_exr": [("-half", ["-half", MISSING]), ("-e", ["-e", "-1", MISSING]),
               ("-r", ["-r", MISSING])],
    "genbox": [("-i", ["-i"]), ("-b", ["-b", "0.1"]), ("-r", ["-r", "0.1"]),
               ("-n", ["-r", "0.1", "-n", "4"]), ("-s", ["-s"])],
    "genworm": [("-e", ["-e", "a = 1"]), ("-f", ["-f", MISSING])],
    "xform": [("-t", ["-t", "1", "2", "3", MISSING]), ("-rx", ["-rx", "30", "-s", "2", MISSING]),
              ("-mx", ["-I", "-mx", MISSING]), ("-n", ["-n", "a", "-m", "b", MISSING]),
              ("-a", ["-a", "3", "-t", "1", "0", "0", "-i", "2", MISSING]),
              ("-c", ["-c", MISSING]), ("-f", ["-f", MISSING])],
    "gensky": [("+s", ["+s"]), ("-c", ["-c", "-g", "0.3"]), ("-i", ["-i", "-t", "3"]),
               ("-a", ["-a", "40", "-o", "100", "-m", "105"]), ("-y", ["-y", "2020"]),
               ("-b", ["-b", "10", "-r", "0"]), ("-u", ["-u", "-B", "50"])],
    "rview": [("-x", ["-x", "64", "-y", "64", MISSING]), ("-pe", ["-pe", "+1", MISSING]),
              ("-N", ["-N", "2", MISSING]), ("--png", ["--png", "p.png", MISSING]),
              ("--window", ["--no-window", "-vtv", "-ab", "1", MISSING])],
    "ximage": [("-e", ["-e", "+1", MISSING]), ("-e", ["-e", "auto", MISSING]),
               ("-g", ["-g", "2.2", MISSING]), ("--png", ["--png", "p.png", MISSING]),
               ("--window", ["--no-window", MISSING])],
    "probemap": [("-i", ["-i", "ball", "-o", "latlong", MISSING]),
                 ("-x", ["-x", "64", "-y", "32", MISSING]), ("-s", ["-s", "2", MISSING]),
                 ("-vd", ["-vd", "1", "0", "0", "-vu", "0", "1", "0", MISSING])],
    # demo's values out of range stop it before it renders anything
    "demo": [("--size", ["--size", "0"]), ("--ab", ["--ab", "-1"]),
             ("--probe-size", ["--probe-size", "0"]), ("--dir", ["--dir", "d", "--size", "0"])],
    "shims": [("--list", ["--list"]), ("--force", ["--force", "--list"])],
    "mksource": [("-t", ["-t", "100", "-a", "10", "-o", "r.hdr", MISSING])],
    "radcompare": [("-rel", ["-rel", "0.007", "-rms", "0.1", "-max", "1.5", MISSING, MISSING]),
                   ("--reduce", ["--reduce", "-h", "--stats", MISSING, MISSING]),
                   ("-c#", ["-c#", "-v", "-w", MISSING, MISSING]),
                   ("--heatmap", ["--heatmap", "h.png", "--diff", "d.hdr", MISSING, MISSING])],
    "falsecolor": [("-s", ["-s", "2e5", "-log", "5", "-i", MISSING]),
                   ("-cl", ["-cl", "-n", "4", "-l", "lux", "-i", MISSING]),
                   ("-o", ["-o", "x.png", "-m", "1", "-i", MISSING]),
                   ("-pal", ["-pal", "hot", "-e", "-cp", "-lw", "80", "-lh", "160", "-d", "1",
                             "-i", MISSING]),
                   ("-ip", ["-ip", MISSING, "-cb"]), ("-p", ["-p", MISSING, "-i", MISSING])],
    "probeseq": [("build", ["build", "-p", MISSING, "-radius", "0.1", "-camera", "0", "0", "1",
                            "-o", "out.seq", "a.hdr"]),
                 ("check", ["check", MISSING]),
                 ("precompute", ["precompute", "-n", "1", "-o", "d.npz", MISSING]),
                 ("simplify", ["simplify", "-t", "0.05", "-floor", "0.01", "-o", "s.seq",
                               MISSING])],
}


@pytest.fixture
def run(capsys, monkeypatch, tmp_path):
    """run(command, args) -> (status, stdout, stderr), in-process, in an empty directory."""
    monkeypatch.chdir(tmp_path)

    def run_in_process(command: str, args: list[str]):
        with open(os.devnull) as stdin:
            monkeypatch.setattr(sys, "stdin", stdin)
            try:
                status = run_command(command, list(args))
            finally:
                diagnostics.set_warnings_enabled(True)   # oconv -w must not leak into others
        captured = capsys.readouterr()
        return status, captured.out, captured.err

    return run_in_process


def help_text(command: str) -> str:
    import importlib
    return importlib.import_module(f"pyrad.commands.{command}").HELP


def split_items(text: str) -> list[str]:
    """Comma-separated items, commas inside parentheses kept."""
    items, depth, current = [], 0, ""
    for char in text:
        depth += (char == "(") - (char == ")")
        if char == "," and depth == 0:
            items.append(current.strip())
            current = ""
        else:
            current += char
    items.append(current.strip())
    return [item for item in items if item]


def unsupported_items(text: str) -> list[list[str]]:
    """The words (option and metavariables, explanation dropped) of each rejected item."""
    start = text.index(NOT_SUPPORTED) + len(NOT_SUPPORTED)
    paragraph = " ".join(text[start:].split("\n\n")[0].split()).rstrip(".")
    if paragraph.startswith("none"):
        return []
    return [item.split("(")[0].split() for item in split_items(paragraph)]


def rejection_cases():
    return list(_rejection_cases())


def _rejection_cases():
    for command in available_commands():
        for words in unsupported_items(help_text(command)):
            yield pytest.param(command, words, id=f"{command} {' '.join(words)}")


def supported_cases():
    return list(_supported_cases())


def _supported_cases():
    for command, samples in SUPPORTED.items():
        for option, args in samples:
            yield pytest.param(command, option, args, id=f"{command} {' '.join(args[:3])}")


def test_every_command_has_a_sample_and_a_not_supported_line():
    assert set(SUPPORTED) == set(available_commands()) == set(COMMANDS)
    for command in COMMANDS:
        assert help_text(command).count(NOT_SUPPORTED) == 1, command


def test_item_parser():
    text = "x\n\nNot supported (rejected with a message): -a n (one, two), -b,\n-c x y.\n\nz"
    assert unsupported_items(text) == [["-a", "n"], ["-b"], ["-c", "x", "y"]]
    assert unsupported_items(f"{NOT_SUPPORTED} none (all accepted).") == []


@pytest.mark.parametrize("command", list(COMMANDS))
def test_help_exits_0_and_names_the_command(run, command):
    for word in ("-help", "--help"):
        status, out, err = run(command, [word])
        assert status == 0 and err == ""
        assert f"pyrad {command}" in out and NOT_SUPPORTED in out


def test_help_through_the_console_script():
    result = subprocess.run([sys.executable, "-m", "pyrad", "rtrace", "-help"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and "usage: pyrad rtrace" in result.stdout


@pytest.mark.parametrize("command, words", rejection_cases())
def test_unsupported_option_is_rejected_by_name(run, command, words):
    option = words[0]
    args = REJECTION_ARGS.get((command, option))
    if args is None:
        values = [w if "=" in w else "1" for w in words[1:]]
        args = [*PREFIX.get(command, []), option, *values]
    status, out, err = run(command, args)
    assert status in (1, 2), (args, status, err)
    assert option in err, (args, err)
    assert not any(c in err for c in VALUE_COMPLAINTS), (args, err)
    assert "Traceback" not in err


@pytest.mark.parametrize("command, option, args", supported_cases())
def test_supported_option_is_accepted(run, command, option, args):
    words = re.split(r"[\s\[\]|,/()]+", help_text(command))
    assert option in words, f"{option} is not in pyrad {command} -help"
    status, out, err = run(command, [*PREFIX.get(command, []), *args])
    assert not any(refusal in err for refusal in REFUSALS), (args, err)
    assert status in (0, 1, 2) and "Traceback" not in err, (args, status, err)
