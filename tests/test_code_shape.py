"""The shape of the code: small functions with one job (issue #18).

Every function and method of the package is at most MAX_LINES long, counted from its
``def`` line (decorators not included) to its last line, docstring included.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "acausal"
MAX_LINES = 100


def function_lengths(path):
    """(qualified name, first line, length) of every function and method in a file."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = f"{prefix}{child.name}"
                found.append((name, child.lineno, child.end_lineno - child.lineno + 1))
                visit(child, f"{name}.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")
            else:
                visit(child, prefix)

    visit(tree, "")
    return found


def test_the_package_is_found():
    files = list(PACKAGE.rglob("*.py"))
    assert len(files) > 20 and any(f.name == "simulation.py" for f in files)


def test_no_function_is_longer_than_100_lines():
    too_long = [f"{path.relative_to(PACKAGE.parent)}:{line} {name} ({length} lines)"
                for path in sorted(PACKAGE.rglob("*.py"))
                for name, line, length in function_lengths(path) if length > MAX_LINES]
    assert not too_long, (f"functions over {MAX_LINES} lines (split them along their "
                          "stages):\n  " + "\n  ".join(too_long))


def test_the_count_includes_the_docstring(tmp_path):
    body = "\n".join(f"    x{k} = {k}" for k in range(97))
    source = tmp_path / "long.py"
    source.write_text(f'def long():\n    """Doc\n\n    string."""\n{body}\n')
    [(name, line, length)] = function_lengths(source)
    assert (name, line, length) == ("long", 1, 101)
