"""Hostile input files and values: refused by name in one line, never read without limit, never echoed."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from knitcad.cli import main
from knitcad.errors import PatternError, UsageError
from knitcad.input_files import MAX_PATTERN_FILE_BYTES, MAX_REPORT_BYTES, regular_file
from knitcad.knit.pattern import read_pattern_file

#: Address space a subprocess may use: reading /dev/zero without a limit fails far below the machine's memory.
MEMORY_LIMIT = 3 * 2**30


def _limited() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def _knitcad(*args: str, timeout: float = 120, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "knitcad", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=_limited,
        cwd=cwd,
    )


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("knitcad: error: "), err
    return lines[0]


@pytest.fixture()
def fifo(tmp_path) -> Path:
    path = tmp_path / "pipe"
    os.mkfifo(path)
    return path


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["build", "--pattern-file", "/dev/zero"], "pattern file /dev/zero is a character device"),
        (["report", "/dev/zero"], "report /dev/zero is a character device"),
        (["check", "/dev/zero", "--pattern", "kp;pk"], "STEP file /dev/zero is a character device"),
    ],
    ids=["pattern-file", "report", "check"],
)
def test_a_device_is_refused_by_name_before_it_is_read(argv, words, tmp_path) -> None:
    """Before: the pattern file and the report read /dev/zero until the OOM killer (``internal error:
    MemoryError`` under a memory limit); check said ``no such file``."""
    r = _knitcad(*argv, "--out", str(tmp_path / "o")) if argv[0] == "build" else _knitcad(*argv)
    assert r.returncode == 2, r.stderr[-500:]
    assert words in _one_line(r.stderr)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("command", ["build", "report", "check"])
def test_a_fifo_is_refused_by_name_and_never_opened(command, fifo, tmp_path) -> None:
    """Before: ``build --pattern-file FIFO`` blocked until killed; ``check FIFO`` said ``no such file``."""
    argv = {
        "build": ["build", "--pattern-file", str(fifo), "--out", str(tmp_path / "o")],
        "report": ["report", str(fifo)],
        "check": ["check", str(fifo), "--pattern", "kp;pk"],
    }[command]
    r = _knitcad(*argv, timeout=60)
    assert r.returncode == 2
    assert "is a FIFO (named pipe), not a regular file" in _one_line(r.stderr)


def test_files_past_the_size_limits_are_refused_before_a_byte_is_read(tmp_path) -> None:
    big = tmp_path / "big.txt"
    with open(big, "wb") as fh:  # sparse: no disk used, no byte read
        fh.truncate(MAX_REPORT_BYTES + 1)
    with pytest.raises(UsageError, match="more than the 16,777,216"):
        read_pattern_file(big)
    r = _knitcad("report", str(big))
    assert r.returncode == 2 and f"more than the {MAX_REPORT_BYTES:,}" in _one_line(r.stderr)
    ok = tmp_path / "ok.txt"
    ok.write_bytes(b"kp\n" * 10)
    assert regular_file(ok, "pattern file", MAX_PATTERN_FILE_BYTES) == 30


def test_a_symlink_to_a_regular_file_is_read(tmp_path) -> None:
    target = tmp_path / "p.txt"
    target.write_text("kp\npk\n")
    link = tmp_path / "link.txt"
    link.symlink_to(target)
    assert read_pattern_file(link).to_string() == "kp;pk"
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    with pytest.raises(PatternError, match="no such file"):
        read_pattern_file(tmp_path / "dangling")


SECRET = "zorro:$6$s3cr3tz$hashhashhash:19000:0:99999:7:::\n"


def test_a_file_that_is_not_a_pattern_is_not_echoed(tmp_path) -> None:
    """Before: ``/etc/shadow:1, column 1: unknown stitch 'r'`` (a study named it as pattern-file)."""
    secret = tmp_path / "shadow"
    secret.write_text(SECRET)
    with pytest.raises(PatternError) as caught:
        read_pattern_file(secret)
    message = str(caught.value)
    assert f"{secret}:1, column 1: not a stitch" in message
    assert "'z'" not in message and "zorro" not in message and "s3cr3tz" not in message
    # A pattern file with a typo still says where.
    typo = tmp_path / "typo.txt"
    typo.write_text("kpkp\nkpxp\n")
    with pytest.raises(PatternError, match=r"typo.txt:2, column 3: not a stitch \(use k for knit, p for purl\)"):
        read_pattern_file(typo)
    binary = tmp_path / "bin"
    binary.write_bytes(b"kp\n\xff\xfe secret")
    with pytest.raises(PatternError, match="not UTF-8 text") as caught:
        read_pattern_file(binary)
    assert "secret" not in str(caught.value)


def test_a_study_does_not_echo_a_file_named_as_its_pattern(tmp_path, capsys) -> None:
    secret = tmp_path / "shadow"
    secret.write_text(SECRET)
    study = tmp_path / "s.toml"
    study.write_text(f'[[case]]\npattern-file = "{secret}"\n')
    assert main(["sweep", str(study), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "not a stitch" in err and "'z'" not in err and "zorro" not in err
    assert not (tmp_path / "o").exists()
    assert main(["build", "--pattern-file", str(secret), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "not a stitch" in err and "zorro" not in err


def test_a_truncated_step_file_prints_knitcad_s_line_only(tmp_path, synth) -> None:
    """Before: OpenCascade's coloured ``**** ERR StepFile : Undefined Parsing`` lines on stdout first."""
    from knitcad.cad import make_yarn_solids, write_step
    from knitcad.params import FabricParams

    R = FabricParams().yarn_radius
    a, b = synth.crossing_courses(2 * R + 0.005)
    step = write_step(make_yarn_solids([a, b], R), tmp_path / "f.step")
    trunc = tmp_path / "trunc.step"
    trunc.write_bytes(step.read_bytes()[: step.stat().st_size // 2])
    r = _knitcad("check", str(trunc), "--pattern", "k;k")
    assert r.returncode == 2
    assert r.stdout == ""
    line = _one_line(r.stderr)
    assert "unreadable STEP file" in line and "\x1b[" not in r.stderr and "ERR StepFile" not in r.stderr


def test_report_values_its_files_never_hold_are_not_a_report(built, tmp_path, capsys) -> None:
    """Before: exit 0 printing ``inf``/``nan``; ``ValueError``/``RecursionError`` as internal errors (exit 1);
    ``version 2.0 is not one this knitcad reads (1 to 2)``."""
    good = json.loads((built.out / "report.json").read_text())

    def edited(change) -> str:
        rep = json.loads(json.dumps(good))
        change(rep)
        return json.dumps(rep, allow_nan=True)

    cases = {
        "inf": (edited(lambda r: r["parameters"].update(wale_spacing=float("inf"))), "Infinity is not a JSON number"),
        "nan": (edited(lambda r: r["parameters"].update(wale_spacing=float("nan"))), "NaN is not a JSON number"),
        "huge": (edited(lambda r: r["parameters"].update(wale_spacing=1e308)).replace("1e+308", "1e999"), "finite"),
        "status": (edited(lambda r: r.update(status="bogus")), "status must be one of 'ok', 'failed'"),
        "negative": (edited(lambda r: r["parameters"].update(yarn_radius=-5)), "yarn_radius must be above 0"),
        "pattern": (edited(lambda r: r.update(pattern="kp;p")), "rows of different lengths"),
        "size": (edited(lambda r: r["pattern_size"].update(columns=3)), "pattern_size says 3 x 4"),
        "digits": ('{"format": "knitcad-report", "format_version": ' + "9" * 5000 + "}", "a number too long"),
        "nested": ("[" * 100_000, "nested too deep"),
        "version": (edited(lambda r: r.update(format_version=2.0)), "format_version must be a whole number, got 2.0"),
        "bigint": (edited(lambda r: r["pattern_size"].update(rows=10**4000)), "a whole number from 0 to"),
    }
    for name, (text, words) in cases.items():
        path = tmp_path / f"{name}.json"
        path.write_text(text)
        assert main(["report", str(path)]) == 2, name
        out, err = capsys.readouterr()
        line = _one_line(err)
        assert out == "" and "not a knitcad report" in line and words in line, (name, line)
        assert "internal error" not in line


@pytest.mark.parametrize(
    "argv",
    [
        ["cells", "-W", "1e300"],
        ["cells", "-W", "1e100"],
        ["cells", "-W", "1e10"],
        ["cells", "-C", "1e308"],
        ["cells", "-R", "1e-300", "-W", "1e-299", "-C", "1e-299", "--gap", "0"],
        ["build", "kp;pk", "-W", "1e300", "--formats", "json"],
    ],
    ids=["W1e300", "W1e100", "W1e10", "C1e308", "tiny", "build-W1e300"],
)
def test_huge_or_tiny_lengths_are_refused_before_any_kernel_runs(argv, tmp_path) -> None:
    """Before: exit 139 (segfault) or 134 (``corrupted double-linked list``) in the compiled energy; 1e10 ran."""
    extra = ["--out", str(tmp_path / "o")] if argv[0] == "build" else []
    r = _knitcad(*argv, *extra, timeout=300)
    assert r.returncode == 2, r.stderr[-1000:]
    line = _one_line(r.stderr)
    assert "--wale-spacing" in line or "--course-spacing" in line or "--yarn-radius" in line
    assert not (tmp_path / "o").exists()
