"""The C ABI's settings structs against the one schema (issue 25).

``aw_settings`` and ``aw_arm_settings`` in ``armweight/armweight.h`` are written out by hand,
as C needs them. These tests read their fields from the installed header itself, build the
same layout with :mod:`ctypes`, fill it with the library's ``aw_*_settings_init`` and compare
every field, by name and default, with :class:`armweight.control.LawSettings` and
:class:`armweight.control.ArmLawSettings` (themselves checked against the C++ structs in
``tests/test_settings.py``): a field added or changed on one side fails until the others
follow.
"""

import ctypes
import dataclasses
import re
from pathlib import Path

import pytest

import armweight
from armweight.control.settings import ArmLawSettings, LawSettings

HEADER = Path(armweight.get_include()) / "armweight" / "armweight.h"
C_TYPES = {"double": ctypes.c_double, "int": ctypes.c_int, "size_t": ctypes.c_size_t}
# Set at create, not in the C struct: alpha (an argument of aw_*_create), feedback (the
# name, "bc" or "feedforward"). struct_size is the C struct's own.
NOT_IN_C = {"alpha", "feedback"}


def _c_fields(struct):
    """(name, C type) of each field of ``typedef struct <struct> {...}``, in order."""
    text = HEADER.read_text(encoding="utf-8")
    name = re.escape(struct)
    body = re.search(rf"typedef struct {name} \{{(.*?)\}} {name};", text, re.S)
    assert body, f"no typedef struct {struct} in {HEADER}"
    code = re.sub(r"/\*.*?\*/", "", body.group(1), flags=re.S)
    found = []
    for kind, names in re.findall(r"\b(double|int|size_t)\s+([^;]+);", code):
        found.extend((name.strip(), kind) for name in names.split(","))
    return found


def _struct(name):
    fields = _c_fields(name)
    return type(name, (ctypes.Structure,), {"_fields_": [(n, C_TYPES[k]) for n, k in fields]})


def _library(component, init):
    library = ctypes.CDLL(armweight.get_library(component))
    getattr(library, init).restype = ctypes.c_int
    return library


@pytest.mark.parametrize(
    ("struct", "init", "component", "schema"),
    [
        ("aw_settings", "aw_settings_init", "law", LawSettings),
        ("aw_arm_settings", "aw_arm_settings_init", "arm", ArmLawSettings),
    ],
)
def test_the_c_struct_has_the_schemas_fields_and_defaults(struct, init, component, schema):
    layout = _struct(struct)
    names = [n for n, _ in layout._fields_]
    assert names[0] == "struct_size"  # the ABI policy: every public struct starts with it
    expected = {f.name for f in dataclasses.fields(schema)} - NOT_IN_C
    assert set(names[1:]) == expected
    settings = layout()
    library = _library(component, init)
    assert getattr(library, init)(ctypes.byref(settings), ctypes.sizeof(layout)) == 0
    assert settings.struct_size == ctypes.sizeof(layout)
    defaults = schema()
    for name in names[1:]:
        want = getattr(defaults, name)
        if name == "fallback":  # the C ABI's AW_FALLBACK_* codes
            want = ("zero", "transparent").index(want)
        assert getattr(settings, name) == want, name


def test_a_struct_size_the_library_does_not_know_is_refused():
    layout = _struct("aw_settings")
    library = _library("law", "aw_settings_init")
    settings = layout()
    # AW_ERROR_VERSION (-3): a caller whose header is newer than the library, or garbage.
    assert library.aw_settings_init(ctypes.byref(settings), ctypes.sizeof(layout) + 8) == -3
    assert library.aw_settings_init(ctypes.byref(settings), 4) == -3
