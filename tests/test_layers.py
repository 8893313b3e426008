"""armlib's layers: each module imports only from its own layer or the layers below it.

models < laws < sim < notebook; ``_checks`` may be imported by every layer and imports none;
the package's ``__init__`` re-exports them all. The imports are read from the source (every
``import`` and ``from ... import`` statement, functions' bodies included), not by running it.
"""

from __future__ import annotations

import ast
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1] / "armlib"
ORDER = ("_checks", "models", "laws", "sim", "notebook")


def _layer(module: str) -> str | None:
    """The layer of a dotted module name inside armlib ("armlib.sim.fused" -> "sim"), or None."""
    parts = module.split(".")
    if parts[0] != "armlib" or len(parts) == 1:
        return None
    return parts[1]


def _module_name(path: pathlib.Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def armlib_imports(path: pathlib.Path) -> list[tuple[int, str]]:
    """(line, dotted armlib module) for every import of an armlib module in ``path``."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "armlib"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module.split(".")[0] != "armlib":
                continue
            if _layer(module) is None or len(module.split(".")) == 2:  # "from armlib.laws import x"
                found += [(node.lineno, f"{module}.{a.name}") for a in node.names]
            else:
                found.append((node.lineno, module))
    return found


def _modules():
    return sorted(p for p in ROOT.rglob("*.py") if p != ROOT / "__init__.py")


def test_every_module_has_a_layer():
    for path in _modules():
        assert _layer(_module_name(path)) in ORDER, f"{path} lies outside the layers {ORDER}"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_point_down(path):
    own = _layer(_module_name(path))
    for line, module in armlib_imports(path):
        target = _layer(module)
        assert target in ORDER, f"{path}:{line} imports {module}, which is in no layer"
        if own == "_checks":
            assert False, f"{path}:{line}: _checks imports nothing of armlib, got {module}"
        assert ORDER.index(target) <= ORDER.index(own), (
            f"{path}:{line} ({own}) imports {module} ({target}), a layer above it: "
            f"the order is {' < '.join(ORDER)}")


def test_the_rule_catches_an_upward_import(tmp_path, monkeypatch):
    """The reader sees through relative imports: a law importing the simulator is found."""
    fake = tmp_path / "armlib"
    (fake / "laws").mkdir(parents=True)
    law = fake / "laws" / "bad.py"
    law.write_text("def f():\n    from ..sim import simulate\n    return simulate\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", fake)
    assert armlib_imports(law) == [(2, "armlib.sim.simulate")]
    with pytest.raises(AssertionError, match="a layer above it"):
        test_imports_point_down(law)


def test_the_flat_api_holds_what_each_layer_exports():
    import armlib
    from armlib import laws, models, notebook, sim

    for sub in (models, laws, sim, notebook):
        missing = sorted(set(sub.__all__) - set(armlib.__all__))
        assert not missing, f"armlib.{sub.__name__.split('.')[-1]} exports {missing}, armlib does not"
    assert all(hasattr(armlib, name) for name in armlib.__all__)
