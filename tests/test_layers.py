"""Layers only point down: no module imports from a package above its own in the data flow."""

import ast
from pathlib import Path

import pytest

import armweight

# The data flow, lowest first (docs/architecture in the package docstring): a package may import
# from its own level and the levels below, never from a level above.
LEVELS = (
    # _core: the compiled native core (cpp/); _structs: dataclasses into its structs
    ("errors", "executor", "_core", "_structs"),
    ("io",),
    ("models",),
    ("identify", "arm"),
    ("control",),
    ("sim",),
    ("signals", "evaluate"),
    ("analysis",),
    ("report",),
    ("study",),
    # session: the host's side of a device session (schedules compiled from protocol files)
    ("session",),
    # whole: a paper's whole session, protocols run by the host and the offline steps between
    ("whole",),
    ("cli",),
)
LEVEL = {package: k for k, packages in enumerate(LEVELS) for package in packages}
# Evaluation must not know that a recording came from a simulator, although sim is below it;
# and the simulator's ground truth must not come from the estimators it is used to test.
FORBIDDEN = {
    **{package: {"sim"} for package in ("signals", "evaluate", "analysis", "report")},
    "sim": {"identify"},
    # The host drives a device from the simulator's, control's and models' pieces; the offline
    # tables, reports and study are not on its path.
    "session": {"analysis", "report", "study"},
}
ROOT = Path(armweight.__file__).parent


def _package(path: Path) -> str:
    parts = path.relative_to(ROOT).parts
    return parts[0].removesuffix(".py")


def _imported_packages(source: str, module: tuple):
    """(line, package) of every ``armweight.<package>`` a module imports, relative ones too.

    ``module`` is the module's dotted name as a tuple, e.g. ``("armweight", "io", "params")``.
    """
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against this module's package
                base = module[: len(module) - node.level]
                names = [".".join((*base, node.module or ""))]
            else:
                names = [node.module or ""]
            names += [f"{names[0]}.{a.name}" for a in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "armweight" and len(parts) > 1 and parts[1] in LEVEL:
                yield node.lineno, parts[1]


def _modules():
    return sorted(p for p in ROOT.rglob("*.py") if _package(p) in LEVEL)


def test_every_package_has_a_level():
    packages = {_package(p) for p in ROOT.rglob("*.py")} - {"__init__", "__main__", "_version"}
    assert packages <= set(LEVEL), sorted(packages - set(LEVEL))


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_import_from_a_higher_layer(path):
    own = _package(path)
    module = ("armweight", *path.relative_to(ROOT).with_suffix("").parts)
    wrong = [
        f"line {line}: {own} imports {target}"
        for line, target in _imported_packages(path.read_text(encoding="utf-8"), module)
        if LEVEL[target] > LEVEL[own] or target in FORBIDDEN.get(own, ())
    ]
    assert not wrong


def test_the_checker_sees_absolute_and_relative_imports():
    source = "import armweight.cli\nfrom armweight.sim import able\nfrom ..study import run\n"
    targets = {t for _, t in _imported_packages(source, ("armweight", "io", "probe"))}
    assert targets == {"cli", "sim", "study"}
