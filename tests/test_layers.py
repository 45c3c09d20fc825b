"""Validation apart from the solvers: validation/ imports the components, no component imports
validation/, a plotting library or a test, and validation/ runs its cases through the
components' own interfaces rather than the CLI's internals."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN_IN_COMPONENTS = ("validation", "matplotlib", "tests")
# the CLI's internals: the command-line module and the modules it keeps private
FORBIDDEN_IN_VALIDATION = ("wavecouple.cli",)


def _modules(tree: ast.AST) -> set[str]:
    """Every absolute module an import statement names, at any depth (function-level too)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module)
    return out


def _under(name: str, packages: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in packages)


def _sources(folder: str) -> list[Path]:
    return sorted((ROOT / folder).rglob("*.py"))


def _path_edits(tree: ast.AST) -> set[str]:
    """Calls that reach a module outside the import path (a test, a script) by editing it."""
    calls = {ast.unparse(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
    return {"sys.path.insert", "sys.path.append",
            "importlib.util.spec_from_file_location"} & calls


@pytest.mark.parametrize("path", _sources("components"), ids=lambda p: str(p.relative_to(ROOT)))
def test_a_component_imports_neither_validation_nor_matplotlib_nor_tests(path: Path) -> None:
    tree = ast.parse(path.read_text())
    bad = {m for m in _modules(tree) if _under(m, FORBIDDEN_IN_COMPONENTS)}
    assert not bad, (path, bad)
    assert not _path_edits(tree), path


def test_the_validation_package_holds_the_cases_and_imports_the_components() -> None:
    sources = _sources("validation")
    assert sources
    used = set().union(*(_modules(ast.parse(p.read_text())) for p in sources))
    assert any(_under(m, ("components",)) for m in used)


@pytest.mark.parametrize("path", _sources("validation"), ids=lambda p: str(p.relative_to(ROOT)))
def test_validation_imports_no_test(path: Path) -> None:
    """The tests import validation/'s oracles, cases and scenes, never the reverse (nor
    does validation read a file under tests/)."""
    tree = ast.parse(path.read_text())
    bad = {m for m in _modules(tree) if _under(m, ("tests",))}
    assert not bad, (path, bad)
    assert not _path_edits(tree), path
    docs = {id(n.body[0].value) for n in ast.walk(tree)
            if isinstance(n, ast.Module | ast.ClassDef | ast.FunctionDef) and n.body
            and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
    paths = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
             and isinstance(n.value, str) and id(n) not in docs
             and (n.value == "tests" or n.value.startswith("tests/"))}
    assert not paths, (path, paths)


@pytest.mark.parametrize("path", _sources("validation"), ids=lambda p: str(p.relative_to(ROOT)))
def test_validation_uses_no_cli_internals(path: Path) -> None:
    names = _modules(ast.parse(path.read_text()))
    bad = {m for m in names if _under(m, FORBIDDEN_IN_VALIDATION)
           or (m.startswith("wavecouple.") and any(s.startswith("_") for s in m.split(".")))}
    assert not bad, (path, bad)


def test_components_import_neither_wavecouple_nor_each_other() -> None:
    """The composition root (wavecouple/) imports the components' options models, never
    the reverse; a component uses only the shared leaf modules directly under components/
    (options, data, resources, linear_waves, restore_check, ...), which import no component."""
    shared = tuple(f"components.{p.stem}" for p in (ROOT / "components").glob("*.py")
                   if p.stem != "__init__")
    for path in (ROOT / "components").rglob("*.py"):
        parts = path.relative_to(ROOT / "components").parts
        if len(parts) == 1:                            # a shared module: a leaf
            for name in _modules(ast.parse(path.read_text())):
                assert not name.startswith("wavecouple"), (path, name)
                assert not name.startswith("components.") or name.startswith(shared), \
                    (path, name)
            continue
        own = f"components.{parts[0]}"
        for name in _modules(ast.parse(path.read_text())):
            assert not name.startswith("wavecouple"), (path, name)
            if name.startswith("components.") and not name.startswith(shared):
                assert name == own or name.startswith(own + "."), (path, name)
