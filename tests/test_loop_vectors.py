"""The simulator's closed loop reproduces its stored trajectories (tests/data/loop_vectors).

The vectors were written by the Python loop before the native one replaced it (issue 13); the two
ARMin-like cases were regenerated once since, after a check of the change (README.md). Each
case reruns the same public protocol (``simulate_block``, ``simulate_calibration``,
``simulate_robot_excitation``) with the same seeds, and every stored column must match: the
trajectory (t, q, dq), the force the law saw, the torques, the law's target and codes, the
labels, the blocks' EMG and the user's load belief per movement.
"""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parent / "data" / "loop_vectors"
MANIFEST = json.loads((DATA / "manifest.json").read_text(encoding="utf-8"))
#: Absolute tolerance in the columns' SI units (rad, rad/s, N, N·m, V, s).
ATOL = 1e-9
CODES = ("law_mode", "saturated", "movement", "pose")


def _generator():
    spec = importlib.util.spec_from_file_location("loop_vectors_generate", DATA / "generate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("name", sorted(MANIFEST["cases"]))
def test_the_loop_reproduces_its_stored_trajectories(name):
    case = MANIFEST["cases"][name]
    columns, extra = _generator().run_case(case["kind"], case["options"])
    stored = np.load(DATA / f"{name}.npz")
    emg = {f"emg:{c}": v for c, v in extra.pop("emg", {}).items()}
    now = {**columns, **emg}
    assert sorted(now) == sorted(stored.files)
    assert len(now["t"]) == case["rows"]
    for column in stored.files:
        if column in CODES:
            np.testing.assert_array_equal(now[column], stored[column], err_msg=column)
        else:
            np.testing.assert_allclose(now[column], stored[column], rtol=0, atol=ATOL,
                                       err_msg=f"{name}: {column}")  # fmt: skip
    if "load_belief_per_movement" in case:
        np.testing.assert_allclose(extra["load_belief_per_movement"],
                                   case["load_belief_per_movement"], rtol=0, atol=ATOL)  # fmt: skip
