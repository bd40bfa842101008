"""The check behind the regeneration of the two ARMin-like vectors (README.md).

Before: the loop logged J's recordings at a period's end (the state after MuJoCo's steps
beside the torques applied during them) and the cuff sensors' errors were added afterwards.
After: a row is what held at the period's start and what was applied over the period, as on
the ABLE-like plant, and the sensors are the loop's. With an ideal sensor the two must agree
exactly, up to that convention: the state columns (q, the cuff wrenches) one row apart, the
commands (motor torques, the elbow's and pronation's torques) and the labels row for row, t
by one period.

Usage, at the commit before the change and at the change:
``python bridge_arm.py save OUT.npz``; then ``python bridge_arm.py compare OLD.npz NEW.npz``.
"""

import importlib.util
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
STATE = ("q_", "_cuff_")
COMMANDS = ("tau_motor_", "tau_h_elbow_flexion", "tau_h_pronation", "pose", "condition")


def save(path):
    from armweight.sim import arm_protocols, armin

    spec = importlib.util.spec_from_file_location("generate", HERE / "generate.py")
    generate = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(generate)
    ideal = armin.WrenchSensor(0.0, 0.0, 0.0, 0.0)
    calibration, efficacy = arm_protocols.simulate_arm_calibration, arm_protocols.simulate_efficacy
    arm_protocols.simulate_arm_calibration = lambda *a, **k: calibration(*a, sensor=ideal, **k)
    arm_protocols.simulate_efficacy = lambda *a, **k: efficacy(*a, sensor=ideal, **k)
    generate.STRIDE = 1
    out = {}
    for name, (kind, options) in generate.cases().items():
        if name.startswith("arm"):
            columns, _ = generate.run_case(kind, options)
            out.update({f"{name}:{c}": v for c, v in columns.items()})
    np.savez_compressed(path, **out)


def compare(old_path, new_path) -> int:
    old, new = np.load(old_path), np.load(new_path)
    worst = 0.0
    for key in sorted(old.files):
        column = key.split(":", 1)[1]
        a, b = old[key], new[key]
        if column.startswith(STATE[0]) or STATE[1] in column:
            error = np.max(np.abs(a[:-1] - b[1:]))
        elif column.startswith(COMMANDS):
            error = np.max(np.abs(a - b))
        elif column == "t":
            error = np.max(np.abs((a - a[0]) - (b - b[0])))
        else:
            continue
        worst = max(worst, float(error))
        print(f"{key:40s} {error:.3g}")
    print(f"largest difference {worst:.3g}")
    return 0 if worst <= 1e-12 else 1


if __name__ == "__main__":
    if sys.argv[1:2] == ["save"]:
        save(sys.argv[2])
    else:
        raise SystemExit(compare(sys.argv[2], sys.argv[3]))
