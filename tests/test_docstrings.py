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

# Docstrings being written in files someone else is editing now (issue 11): each is expected to
# fail until then, and strict, so that an entry comes off this list as soon as it passes.
BEING_WRITTEN = pytest.mark.xfail(strict=True, reason="issue 11: docstring being written")
BEING_WRITTEN_NAMES = (
    # src/armweight/analysis/recordings.py
    "armweight.analysis.recordings.companion_path",
    "armweight.analysis.recordings.output_paths",
    # src/armweight/io/recording.py
    "armweight.io.recording.sidecar_path",
    # src/armweight/sim/protocols.py
    "armweight.sim.protocols.PositionLaw",
    "armweight.sim.protocols.ground_truth",
    "armweight.sim.protocols.nominal_compensation",
    "armweight.sim.protocols.simulate_robot_excitation",
    # src/armweight/study/
    "armweight.study.j_tasks.efficacy_task",
    "armweight.study.j_tasks.sensitivity_task",
    "armweight.study.j_tasks.workspace_task",
    "armweight.study.run.JOutcome",
    "armweight.study.run.run_j",
    "armweight.study.run.run_v",
    "armweight.study.stages.digest",
    "armweight.study.v_tasks.BlockResult",
    "armweight.study.v_tasks.ValidationResult",
    "armweight.study.v_tasks.block_task",
    "armweight.study.v_tasks.identification_task",
    "armweight.study.v_tasks.validation_task",
)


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
    stale = [name for name in BEING_WRITTEN_NAMES if name not in CALLABLES]
    assert not stale, f"not public callables any more: take them off BEING_WRITTEN_NAMES {stale}"


@pytest.mark.parametrize(
    "name",
    [pytest.param(n, marks=BEING_WRITTEN) if n in BEING_WRITTEN_NAMES else n for n in CALLABLES],
)
def test_each_parameter_is_documented(name):
    obj = CALLABLES[name]
    # A dataclass without a docstring gets its signature as one: that documents nothing.
    assert obj.__doc__ and not obj.__doc__.startswith(f"{obj.__name__}("), f"{name}: no docstring"
    missing = [p for p in _parameters(obj) if p not in _documented(obj)]
    kind = "Parameters or Attributes" if inspect.isclass(obj) else "Parameters"
    assert not missing, f"{name}: {missing} not in the docstring's {kind}"
