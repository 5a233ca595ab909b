"""The hand-written ``_core.pyi`` names exactly what the binary exports."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import wmr_gym
from wmr_gym import _core

STUB = Path(wmr_gym.__file__).with_name("_core.pyi")


def _stub_names() -> tuple[set[str], dict[str, set[str]]]:
    tree = ast.parse(STUB.read_text())
    top: set[str] = set()
    members: dict[str, set[str]] = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            top.add(node.name)
            members[node.name] = {
                n.name if isinstance(n, ast.FunctionDef) else n.target.id  # type: ignore[union-attr]
                for n in node.body
                if isinstance(n, ast.FunctionDef) or isinstance(n, ast.AnnAssign)
            }
        elif isinstance(node, ast.FunctionDef):
            top.add(node.name)
        elif isinstance(node, ast.AnnAssign):
            top.add(node.target.id)  # type: ignore[union-attr]
    return top, members


def test_stub_matches_module() -> None:
    top, members = _stub_names()
    public = {n for n in dir(_core) if not n.startswith("_")} | {"__version__"}
    assert top == public
    for cls, names in members.items():
        obj = getattr(_core, cls)
        have = {n for n in dir(obj) if not n.startswith("_") or n == "__init__"}
        if issubclass(obj, BaseException):
            assert names == set()
            continue
        extra = names - have
        assert not extra, f"{cls}: stub names {extra} the binary lacks"
        missing = {n for n in have - names if not n.startswith("_")} - {"__init__"}
        assert not missing, f"{cls}: binary has {missing} the stub lacks"


def test_exception_hierarchy() -> None:
    assert issubclass(_core.RequestError, ValueError)
    assert issubclass(_core.ServerDied, ConnectionError)
    assert issubclass(_core.ServerUnavailable, _core.WmrError)
    assert inspect.isclass(_core.Session)
