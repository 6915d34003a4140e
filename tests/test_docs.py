"""Every public object has a real docstring at run time (the compiled classes' included), and the
stubs of the extension say the same as its runtime docstrings."""

from __future__ import annotations

import inspect
import re
from pathlib import Path
from typing import Any

import pytest

import wmr_fast as w
from wmr_fast import _core

ROOT = Path(__file__).resolve().parents[1]
# Placeholders, and SPEC.md: a design note outside the repository that a user cannot open.
PLACEHOLDERS = re.compile(
    r"see the stub|\bTODO\b|\bFIXME\b|\bXXX\b|^\s*\.\.\.\s*$|\bSPEC\b", re.I | re.M
)


def _public_members(cls: type) -> list[tuple[str, Any]]:
    out = []
    for name, member in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(member, (staticmethod, classmethod)):
            member = member.__func__
        if callable(member) or inspect.isdatadescriptor(member) or isinstance(member, property):
            out.append((name, member))
    return out


def _api() -> list[tuple[str, Any]]:
    items: list[tuple[str, Any]] = []
    for name in w.__all__:
        obj = getattr(w, name)
        items.append((name, obj))
        if inspect.isclass(obj):
            items += [(f"{name}.{m}", member) for m, member in _public_members(obj)]
    return items


def _doc(obj: Any) -> str:
    # Not inspect.getdoc: a class or property must not pass on a parent's docstring.
    return obj.__doc__ or ""


@pytest.mark.parametrize(("name", "obj"), _api(), ids=[n for n, _ in _api()])
def test_every_public_object_has_a_real_docstring(name: str, obj: Any) -> None:
    doc = _doc(obj)
    assert doc.strip(), f"{name} has no docstring"
    assert len(doc.strip()) >= 20, f"{name}: docstring too short to say anything: {doc!r}"
    assert not PLACEHOLDERS.search(doc), f"{name}: placeholder docstring {doc!r}"


def test_the_issue_s_examples_have_docstrings() -> None:
    for obj in (w.Robot, w.Robot.small, w.Reference.circle, w.Reference.from_samples):
        assert _doc(obj).strip()
    assert "see the stub" not in _doc(w.Reference.from_samples)
    assert "Parameters" in _doc(w.Reference.from_samples)


def _stub_docs() -> dict[str, str]:
    """Docstrings of the classes and methods in _core.pyi, by dotted name."""
    import ast

    tree = ast.parse((ROOT / "python" / "wmr_fast" / "_core.pyi").read_text())
    out: dict[str, str] = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            if (d := ast.get_docstring(node)) is not None:
                out[node.name] = d
            for item in node.body:
                if isinstance(item, ast.FunctionDef) and (d := ast.get_docstring(item)):
                    out[f"{node.name}.{item.name}"] = d
    return out


def _words(text: str) -> set[str]:
    return set(re.findall(r"[a-z_]{4,}", text.lower()))


@pytest.mark.parametrize("cls", [_core.Reference, _core.Robot])
def test_stub_and_runtime_docstrings_agree(cls: type) -> None:
    stubs = _stub_docs()
    for name, member in [(cls.__name__, cls), *_public_members(cls)]:
        key = name if name == cls.__name__ else f"{cls.__name__}.{name}"
        runtime = inspect.cleandoc(_doc(member))
        assert runtime, key
        stub = stubs.get(key)
        assert stub is not None, f"{key}: documented at run time but not in _core.pyi"
        # The same subject: the stub's first sentence's words are in the runtime docstring.
        first = _words(stub.split("\n\n")[0])
        missing = first - _words(runtime)
        assert len(missing) <= len(first) // 3, f"{key}: stub and runtime differ: {missing}"


def test_model_md_exists_and_the_readme_links_it() -> None:
    model = (ROOT / "docs" / "MODEL.md").read_text()
    for must in (
        "e = R(θ) (q_r − q)",
        "u_F = (v_r cos e3, w_r)",
        "u_B = K e",
        "σ = max(1,",
        "a_max·Ts",
        "ISE",
        "Converged",
        "Diverged",
        "(rad/s)/m",
        "numpy.median",
    ):
        assert must in model, must
    readme = (ROOT / "README.md").read_text()
    assert "docs/MODEL.md" in readme
    assert "SPEC.md" not in readme  # not in the repository
    assert "u_F = (v_r cos e3, w_r)" in readme


def test_module_docstrings_do_not_point_outside_the_repository() -> None:
    import sys

    names = ("wmr_fast", "wmr_fast.analysis", "wmr_fast.maps", "wmr_fast.sweep", "wmr_fast.config")
    for mod in (sys.modules[n] for n in names):  # wmr_fast.sweep the module, not the function
        assert "SPEC" not in (mod.__doc__ or ""), mod.__name__
