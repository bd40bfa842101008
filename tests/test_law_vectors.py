"""The control laws replay their stored test vectors (tests/data/law_vectors, issue 12).

Each case is a JSON file (the law, its parameter files as dicts, α and the make_law options) and
a CSV of the inputs of every step with the outputs the reference implementation gave. The laws
are built through :func:`~armweight.control.make_law` and stepped through their public
interface only, so the same test checks whichever implementation ``make_law`` returns.
"""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from armweight.control import make_law

DATA = Path(__file__).parent / "data" / "law_vectors"
#: The CSV columns: the inputs of a step, then the law's outputs after it.
COLUMNS = ("q", "dq", "F", "dt", "tau", "mode", "saturated", "target", "integral")
INPUTS = COLUMNS[:4]
CODES = ("mode", "saturated")
CASES = sorted(DATA.glob("*.json"))


def law_files(record) -> dict:
    """The case's parameter files the law reads: some cases carry one it ignored when they were
    frozen (``ff`` for bc, ``params`` for transparent), which make_law now refuses (as the C++
    replay in ``cpp/tests/test_law.cpp``)."""
    law = record["law"]
    return {
        "params": None if law == "transparent" else record["params"],
        "robot": record["robot"],
        "ff": None if law in ("transparent", "bc") else record["ff"],
    }


def build_law(record):
    """A fresh law from a case's JSON record; its gains (``q_min_rad``, ``q_max_rad`` among
    them) are make_law's options by name."""
    return make_law(record["law"], alpha=record["alpha"], **law_files(record), **record["gains"])


def read_vectors(path) -> dict:
    """A case's CSV as one array per column (float; int for mode and saturated)."""
    with open(path, newline="", encoding="ascii") as handle:
        rows = csv.reader(handle)
        header = tuple(next(rows))
        assert header == COLUMNS, f"{path.name}: columns {header}, expected {COLUMNS}"
        columns = list(zip(*rows, strict=True))
    return {
        name: np.array([int(v) for v in values] if name in CODES else [float(v) for v in values])
        for name, values in zip(COLUMNS, columns, strict=True)
    }


def replay(law, q, dq, F, dt) -> dict:
    """Step ``law`` through the inputs; its outputs after every step, as in the CSV."""
    out = {name: [] for name in COLUMNS[4:]}
    for inputs in zip(q, dq, F, dt, strict=True):
        qk, dqk, Fk, dtk = (float(v) for v in inputs)
        out["tau"].append(law.step(q=qk, dq=dqk, F=Fk, dt=dtk))
        out["mode"].append(law.mode_code)
        out["saturated"].append(int(law.saturated))
        out["target"].append(law.last_target)
        out["integral"].append(law.integral)
    return {name: np.array(values) for name, values in out.items()}


def test_every_case_has_its_vectors():
    assert len(CASES) >= 12, f"only {len(CASES)} cases in {DATA}"
    for path in CASES:
        assert path.with_suffix(".csv").is_file(), f"{path.stem}: no CSV"
        record = json.loads(path.read_text(encoding="utf-8"))
        assert record["case"] == path.stem


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_the_law_replays_its_vectors(path):
    record = json.loads(path.read_text(encoding="utf-8"))
    stored = read_vectors(path.with_suffix(".csv"))
    out = replay(build_law(record), *(stored[name] for name in INPUTS))
    for name in COLUMNS[4:]:
        close = np.isclose(out[name], stored[name], rtol=1e-12, atol=1e-12, equal_nan=True)
        where = f"{path.stem}, {name}: first difference at step {np.argmin(close)}"
        if name in CODES:
            np.testing.assert_array_equal(out[name], stored[name], err_msg=where)
        else:
            np.testing.assert_allclose(
                out[name], stored[name], rtol=1e-12, atol=1e-12, equal_nan=True, err_msg=where
            )
