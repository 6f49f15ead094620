"""CLI output paths that cannot be written (issue #22, point 5): one line on stderr naming
the path and the reason, exit code 2 (a usage error, as README says), no traceback, and
nothing computed or written before."""

import errno
import sys
import tempfile

import pytest

from acausal import cli
from acausal.result import Result

MODEL = "library.examples.textbook:damped_oscillator"

#: (command line before the output path, option naming it, command line after it).
WRITERS = {
    "export": (["export", MODEL, "-o"], "-o", []),
    "simulate --csv": (["simulate", MODEL, "--stop-time", "0.1", "--csv"], "--csv", []),
    "simulate --plot": (["simulate", MODEL, "--stop-time", "0.1", "--plot"], "--plot", []),
    "diagram": (["diagram", MODEL, "-o"], "-o", []),
    "fit --plot": (["fit", MODEL, "--data", "missing.csv", "--param", "spring.c", "--plot"],
                   "--plot", []),
    "demo --out": (["demo", "--no-progress", "--out"], "--out", []),
}


def run(capsys, argv):
    code = cli.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err):
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


@pytest.fixture
def blocked(tmp_path, monkeypatch):
    """A regular file where the outputs' folder should be."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("not a folder")
    return tmp_path


@pytest.mark.parametrize("writer", sorted(WRITERS))
def test_file_in_the_way_of_the_folder(writer, blocked, capsys):
    before, option, after = WRITERS[writer]
    target = "afile/sub" if writer == "demo --out" else "afile/sub/out.x"
    code, out, err = run(capsys, [*before, target, *after])
    line = one_line(err)
    assert code == cli.EXIT_USAGE == 2
    assert line.startswith(f"acausal {before[0]}: error: {option} {target}: cannot write it")
    assert line.endswith(f"{blocked / 'afile'} is a file, not a folder")
    assert out == ""                       # nothing ran before the check
    assert sorted(p.name for p in blocked.iterdir()) == ["afile"]


@pytest.mark.parametrize("writer", ["export", "simulate --csv", "diagram"])
def test_output_is_a_folder(writer, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out.x").mkdir()
    before, option, after = WRITERS[writer]
    code, _, err = run(capsys, [*before, "out.x", *after])
    assert code == 2
    assert one_line(err) == (f"acausal {before[0]}: error: {option} out.x: cannot write it: "
                             "it is a folder")


def test_demo_out_is_a_file(blocked, capsys):
    code, out, err = run(capsys, ["demo", "--no-progress", "--out", "afile"])
    assert code == 2 and out == ""
    assert one_line(err) == ("acausal demo: error: --out afile: cannot write in it: it is a "
                             "file, not a folder")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc is Linux's")
@pytest.mark.parametrize("writer", ["export", "simulate --csv", "simulate --plot", "diagram"])
def test_proc_paths(writer, capsys):
    # /proc: no folder can be made in it (the issue's `-o /proc/x/y.fmu`), no file either.
    before, option, after = WRITERS[writer]
    code, out, err = run(capsys, [*before, "/proc/x/y.out", *after])
    assert code == 2 and out == ""
    assert one_line(err) == (f"acausal {before[0]}: error: {option} /proc/x/y.out: cannot "
                             "write it: cannot create the folder /proc/x (No such file or "
                             "directory)")
    code, out, err = run(capsys, [*before, "/proc/y.out", *after])
    assert code == 2 and out == ""
    assert one_line(err) == (f"acausal {before[0]}: error: {option} /proc/y.out: cannot "
                             "write in /proc: No such file or directory")


@pytest.mark.parametrize("writer", sorted(WRITERS))
def test_read_only_file_system(writer, tmp_path, monkeypatch, capsys):
    # What a folder on a read-only file system answers when a file is made in it (root
    # may write into any chmod-ed folder, so the file system's answer is stood in for).
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ro").mkdir()

    def refuse(*args, dir=None, **kwargs):
        raise OSError(errno.EROFS, "Read-only file system", dir)

    monkeypatch.setattr(tempfile, "NamedTemporaryFile", refuse)
    before, option, after = WRITERS[writer]
    target = "ro" if writer == "demo --out" else "ro/out.x"
    code, out, err = run(capsys, [*before, target, *after])
    assert code == 2 and out == ""
    assert one_line(err) == (f"acausal {before[0]}: error: {option} {target}: cannot write "
                             f"in {tmp_path / 'ro'}: Read-only file system")
    assert list((tmp_path / "ro").iterdir()) == []


def test_write_failing_after_the_check(tmp_path, monkeypatch, capsys):
    # The folder takes files but the write itself fails (the disk filled up meanwhile).
    monkeypatch.chdir(tmp_path)

    def full(self, path, names=None):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Result, "to_csv", full)
    code, out, err = run(capsys, ["simulate", MODEL, "--stop-time", "0.1", "--csv", "o.csv"])
    assert code == cli.EXIT_FAILED == 1
    assert out.startswith("simulated damped_oscillator")
    assert one_line(err) == ("acausal simulate: error: cannot write o.csv: No space left on "
                             "device")


def test_unforeseen_os_error_is_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)

    def unreadable(spec):
        raise PermissionError(errno.EACCES, "Permission denied", "model.py")

    monkeypatch.setattr(cli, "load_model", unreadable)
    code, _, err = run(capsys, ["info", "model.py:model"])
    assert code == 1
    assert one_line(err) == "acausal info: error: model.py: Permission denied"
