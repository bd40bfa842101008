"""Every public function and class documents each of its parameters (numpydoc).

The public surface is every name in the ``__all__`` of every public module of ``armweight``
(modules found by :func:`pkgutil.walk_packages`; private modules ``_*`` are not walked, but what
a package re-exports from them is checked once, under the module that defines it). A function's
docstring must have a ``Parameters`` (or ``Other Parameters``) entry for each parameter of its
signature but ``self``/``cls``; a class's, a ``Parameters`` or ``Attributes`` entry for each
parameter of its constructor (the fields of a dataclass). ``a, b : float`` documents both,
``**kwargs`` documents ``kwargs``.
"""

import importlib
import inspect
import pkgutil
from types import ModuleType

import pytest
from numpydoc.docscrape import NumpyDocString

import armweight


def _public_modules() -> list[ModuleType]:
    modules = [armweight]
    for info in pkgutil.walk_packages(armweight.__path__, "armweight."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            modules.append(importlib.import_module(info.name))
    return modules


def _public_callables() -> dict:
    """Qualified name in the defining module → the function or class, each once."""
    found = {}
    for module in _public_modules():
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)):
                continue  # constants
            if not obj.__module__.startswith("armweight."):
                continue  # re-exported from elsewhere
            found.setdefault(f"{obj.__module__}.{obj.__qualname__}", obj)
    return dict(sorted(found.items()))


CALLABLES = _public_callables()


def _parameters(obj) -> list[str]:
    """Parameter names of a function, or of a class's constructor, but ``self``/``cls``."""
    try:
        signature = inspect.signature(obj)
    except ValueError:  # a class that keeps a built-in's constructor (the exceptions)
        return []
    return [name for name in signature.parameters if name not in ("self", "cls")]


def _documented(obj) -> set[str]:
    """Names with an entry in the docstring's parameter sections (``Attributes`` too for a
    class)."""
    doc = NumpyDocString(inspect.cleandoc(obj.__doc__ or ""))
    sections = ["Parameters", "Other Parameters"]
    if inspect.isclass(obj):
        sections.append("Attributes")
    return {
        name.strip().lstrip("\\*")
        for section in sections
        for entry in doc[section]
        for name in entry.name.split(",")
    }


def test_the_walk_sees_the_public_surface_once():
    # Re-exported from a private module, checked once under its defining module.
    assert CALLABLES["armweight.signals._filters.band_pass"] is armweight.signals.band_pass
    assert "armweight.arm.model.identify_arm" in CALLABLES
    assert not any(".__main__." in name for name in CALLABLES)
    assert len(CALLABLES) > 200


@pytest.mark.parametrize("name", list(CALLABLES))
def test_each_parameter_is_documented(name):
    obj = CALLABLES[name]
    # A dataclass without a docstring gets its signature as one: that documents nothing.
    assert obj.__doc__ and not obj.__doc__.startswith(f"{obj.__name__}("), f"{name}: no docstring"
    missing = [p for p in _parameters(obj) if p not in _documented(obj)]
    kind = "Parameters or Attributes" if inspect.isclass(obj) else "Parameters"
    assert not missing, f"{name}: {missing} not in the docstring's {kind}"
