"""The ``knitcad`` program as a whole: one-line errors with one prefix, --help, --debug, ``python -m knitcad``."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from knitcad.cli import main
from knitcad.errors import PatternError


@pytest.mark.parametrize(
    "argv, line",
    [
        (["--bogus"], "knitcad: error: the following arguments are required: COMMAND (see 'knitcad --help')"),
        (["build", "--bogus"], "knitcad: error: unrecognized arguments: --bogus (see 'knitcad build --help')"),
        (["cells", "-x", "1"], "knitcad: error: unrecognized arguments: -x 1 (see 'knitcad cells --help')"),
        (
            ["build", "--gap", "wide"],
            "knitcad: error: argument --gap: invalid float value: 'wide' (see 'knitcad build --help')",
        ),
    ],
    ids=["no-command", "unknown-option", "unknown-option-cells", "bad-value"],
)
def test_argparse_errors_carry_one_prefix(argv, line, tmp_path, capsys, error_line):
    """argparse's errors: ``knitcad: error: `` once, the command named in the hint."""
    assert main([*argv]) == 2
    assert error_line(capsys.readouterr().err) == line


def test_knitcad_errors_carry_one_prefix(tmp_path, capsys, error_line):
    """knitcad's own errors (a PatternError here) print the same one prefix."""
    assert main(["build", "kpkx;kk", "--out", str(tmp_path / "o")]) == 2
    line = error_line(capsys.readouterr().err)
    assert line.startswith("knitcad: error: row 1, column 4: unknown stitch 'x'"), line
    assert line.count("knitcad") == 1, line


def test_error_line_drops_a_prefix_the_message_carries():
    from knitcad.cli.common import error_line

    assert error_line("knitcad: error: knitcad: no\n such file") == "knitcad: error: no such file"
    assert len(error_line("x" * 1000)) == 600


def test_debug_reraises(tmp_path):
    with pytest.raises(PatternError):
        main(["build", "jersy", "--debug", "--out", str(tmp_path / "o")])
    with pytest.raises(PatternError):
        main(["--debug", "build", "jersy", "--out", str(tmp_path / "o")])
    assert not (tmp_path / "o").exists()


# build plumbing with a stand-in fabric (no geometry): failure and subsets


def test_help_lists_commands(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for cmd in ("build", "check", "cells", "report", "preview", "mesh"):
        assert cmd in out


@pytest.mark.parametrize("cmd", ["build", "check", "cells", "report", "preview", "mesh"])
def test_subcommand_help(cmd, capsys):
    assert main([cmd, "--help"]) == 0
    assert "usage: knitcad " + cmd in capsys.readouterr().out


def test_no_command_is_usage_error(capsys, error_line):
    assert main([]) == 2
    error_line(capsys.readouterr().err)


def test_python_dash_m(tmp_path, error_line):
    env = dict(os.environ, KNITCAD_CACHE=str(tmp_path))
    r = subprocess.run(
        [sys.executable, "-m", "knitcad", "--help"], capture_output=True, text=True, env=env, timeout=120
    )
    assert r.returncode == 0 and "build" in r.stdout
    r = subprocess.run(
        [sys.executable, "-m", "knitcad", "build", "jersy", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert r.returncode == 2
    error_line(r.stderr)
