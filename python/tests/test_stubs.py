"""The type stubs shipped with the package (`uee/_uee.pyi`) name every public class, method,
attribute and function of the native module, and nothing it lacks."""
import ast
import inspect
import os

import uee
from uee import _uee


def stub_names():
    path = os.path.join(os.path.dirname(uee.__file__), "_uee.pyi")
    tree = ast.parse(open(path).read())
    names = {"": set()}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            members = set()
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    members.add(item.name)
                elif isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                    members.add(item.target.id)
            names[node.name] = members - {"__init__"}
        elif isinstance(node, ast.FunctionDef):
            names[""].add(node.name)
    return names


def test_the_stubs_are_the_native_module():
    stubs = stub_names()
    public = [n for n in dir(_uee) if not n.startswith("_")]
    classes = {n for n in public if inspect.isclass(getattr(_uee, n))}
    assert classes == set(stubs) - {""}, "classes"
    assert set(public) - classes == stubs[""], "functions"
    for name in classes:
        members = {m for m in dir(getattr(_uee, name)) if not m.startswith("_")}
        assert members == stubs[name], f"{name}: {sorted(members ^ stubs[name])}"
