"""The documentation runs: every ```python block of docs/*.md is executed.

Blocks of one file run in order in one namespace, with a fresh temporary directory as the
working directory (the tutorial saves its plots there). Lines of ```bash blocks that start
with ``acausal `` are run as the CLI (``python -m acausal.cli``) in the same directory and
must exit with 0. The tutorial's plots must exist as PNG files, and docs/reference.md must
be what docs/make_reference.py generates from the current docstrings.
"""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parent.parent / "docs"
FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```", re.S | re.M)
PNG = b"\x89PNG\r\n\x1a\n"


def blocks(path):
    """(language, first line number, code) of every fenced block of a markdown file."""
    text = path.read_text()
    for m in FENCE.finditer(text):
        line = text.count("\n", 0, m.start(2)) + 1
        yield m.group(1), line, m.group(2)


def run_file(path, workdir):
    namespace = {"__name__": f"docs_{path.stem}"}
    ran = 0
    for lang, line, code in blocks(path):
        if lang == "python":
            # Pad with newlines so that tracebacks give the line number in the .md file.
            source = "\n" * (line - 1) + code
            exec(compile(source, str(path), "exec"), namespace)
            ran += 1
        elif lang == "bash":
            for k, cmd in enumerate(code.splitlines()):
                if not cmd.startswith("acausal "):
                    continue
                argv = shlex.split(cmd.split(" #")[0])[1:]
                proc = subprocess.run([sys.executable, "-m", "acausal.cli", *argv],
                                      cwd=workdir, capture_output=True, text=True,
                                      timeout=300)
                assert proc.returncode == 0, (
                    f"{path.name}:{line + k}: `{cmd}` exited with {proc.returncode}\n"
                    f"{proc.stdout}\n{proc.stderr}")
                ran += 1
    return namespace, ran


DOC_FILES = sorted(p.name for p in DOCS.glob("*.md"))


@pytest.mark.parametrize("name", DOC_FILES)
def test_code_blocks_run(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    path = DOCS / name
    _, ran = run_file(path, tmp_path)
    if name != "reference.md":
        assert ran > 0, f"{name} has no executable code block"
    if name == "tutorial.md":
        plots = sorted(set(re.findall(r"\btutorial_\w+\.png\b", path.read_text())))
        assert len(plots) >= 8, plots
        for plot in plots:
            data = (tmp_path / plot).read_bytes() if (tmp_path / plot).exists() else b""
            assert data[:8] == PNG and len(data) > 5000, f"{plot} was not produced"
    import matplotlib.pyplot as plt
    plt.close("all")


def test_reference_is_up_to_date(tmp_path):
    out = tmp_path / "reference.md"
    subprocess.run([sys.executable, str(DOCS / "make_reference.py"), str(out)], check=True,
                   timeout=120)
    assert out.read_text() == (DOCS / "reference.md").read_text(), (
        "docs/reference.md is stale: run python docs/make_reference.py")


def test_readme_code_blocks_run(tmp_path, monkeypatch):
    """README.md's Python blocks run as written, in order, in a fresh folder."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    _, ran = run_file(DOCS.parent / "README.md", tmp_path)
    assert ran >= 3


def test_readme_links_the_docs():
    readme = (DOCS.parent / "README.md").read_text()
    for name in DOC_FILES:
        assert f"docs/{name}" in readme, f"README.md does not link docs/{name}"
