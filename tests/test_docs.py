"""Every public function and class has a numpydoc docstring with a runnable Examples section."""

import importlib
import inspect
import pkgutil

import pytest

import stst


def public_objects():
    for info in pkgutil.walk_packages(stst.__path__, "stst."):
        if info.name == "stst.cli" or info.name.startswith("stst.cli."):
            continue
        module = importlib.import_module(info.name)
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__ == module.__name__:
                yield f"{module.__name__}.{name}", obj


PUBLIC = sorted(public_objects(), key=lambda item: item[0])


@pytest.mark.parametrize(("name", "obj"), PUBLIC, ids=[n for n, _ in PUBLIC])
def test_public_api_has_a_docstring_with_an_example(name, obj):
    doc = inspect.getdoc(obj) or ""
    assert doc, f"{name} has no docstring"
    assert "Examples\n--------" in doc and ">>>" in doc, f"{name}: docstring has no runnable Examples section"
