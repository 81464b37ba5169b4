"""The package's layers: envs publish spec sheets (``nocgym.specs``) and observation
layouts; controllers, estimators, the benchmark and the RL code are built from those,
never from an env module, and envs never import a controller or an analysis."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import nocgym

ROOT = Path(nocgym.__file__).parent

# package (folder or module under nocgym/) -> the nocgym packages it must not import
FORBIDDEN = {
    "controllers": ("nocgym.envs",),
    "estimation": ("nocgym.envs",),
    "bench": ("nocgym.envs",),
    "rl": ("nocgym.envs",),
    "envs": ("nocgym.controllers", "nocgym.analysis"),
    "specs.py": ("nocgym.envs", "nocgym.controllers", "nocgym.estimation"),
    "tags.py": ("nocgym.envs", "nocgym.controllers", "nocgym.estimation"),
}


def _type_checking_only(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def runtime_imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import that runs when the module (or a function of it)
    runs: all but those under ``if TYPE_CHECKING:``."""
    out: list[tuple[int, str]] = []

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _type_checking_only(child):
                for other in child.orelse:
                    visit(other)
                continue
            if isinstance(child, ast.Import):
                out.extend((child.lineno, a.name) for a in child.names)
            elif isinstance(child, ast.ImportFrom) and child.module and child.level == 0:
                out.append((child.lineno, child.module))
                out.extend((child.lineno, f"{child.module}.{a.name}") for a in child.names)
            visit(child)

    visit(ast.parse(path.read_text(), str(path)))
    return out


def _files(part: str) -> list[Path]:
    target = ROOT / part
    return [target] if target.suffix == ".py" else sorted(target.rglob("*.py"))


@pytest.mark.parametrize("part", sorted(FORBIDDEN))
def test_no_runtime_import_across_layers(part):
    files = _files(part)
    assert files, f"nocgym/{part} has no Python files"
    bad = [
        f"{path.relative_to(ROOT.parent)}:{line} imports {module}"
        for path in files
        for line, module in runtime_imports(path)
        if any(module == f or module.startswith(f + ".") for f in FORBIDDEN[part])
    ]
    assert not bad, "\n".join(bad)


def test_the_scan_sees_function_level_imports_and_skips_type_checking(tmp_path):
    source = tmp_path / "m.py"
    source.write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n"
        "    from nocgym.envs.hexrotor import HexrotorEnv\n"
        "def f():\n"
        "    from nocgym.envs import ballbot\n"
        "    import nocgym.controllers.mpc\n"
    )
    modules = [m for _, m in runtime_imports(source)]
    assert "nocgym.envs.ballbot" in modules
    assert "nocgym.controllers.mpc" in modules
    assert not any("hexrotor" in m for m in modules)
