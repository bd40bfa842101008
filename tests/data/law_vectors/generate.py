"""Write the control-law test vectors of this folder from the Python implementation (issue 12).

Run from the root of a clean checkout: ``.venv/bin/python tests/data/law_vectors/generate.py``
(``--commit REV`` and a clean export of REV otherwise: see README.md, it refuses any other
armweight).

Every case builds a law through ``make_law`` from parameter dicts shaped like the files
``armweight identify``, ``identify-robot`` and ``learn-ff`` write, steps it on seeded inputs and
writes ``<case>.json`` (the law and its parameters) and ``<case>.csv`` (inputs and outputs of
every step). The law is built and stepped by the very functions ``tests/test_law_vectors.py``
replays with, each case checks that it reaches the modes it is meant to exercise, and the CSV
is read back and compared bit for bit. ``README.md`` is written last, with the commit and the
mode counts. The output is deterministic: running this again at the same commit rewrites the
same bytes.
"""

import argparse
import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

# The unit notes the writers put in their files (this script runs against one commit only).
from armweight.identify.robot import _UNITS as ROBOT_UNITS
from armweight.io.sagittal_params import _UNITS as SAGITTAL_UNITS

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
DT = 1e-3
NORMAL, HOLDING, FALLBACK = 0, 1, 2

# The fields make_law reads, plus the common ones of every parameter file (schema_version, kind,
# units, provenance). The statistics of a real identification (ci95, fit, poses, ...) are left
# out: no identification was run, and make_law does not read them.
PROVENANCE = {
    "input_sha256": None,
    "inputs": [],
    "armweight_version": "0.1.0",
    "python": None,
    "created_utc": None,
    "note": "test fixture written by tests/data/law_vectors/generate.py, from no input file",
}
ROBOT = {
    "schema_version": 1,
    "kind": "robot_dynamics",
    "inertia_kgm2": 0.043,
    "gravity_cos_Nm": 2.07,
    "gravity_sin_Nm": -0.17,
    "coulomb_Nm": 0.055,
    "viscous_Nms_rad": 0.038,
    "coulomb_velocity_rad_s": 0.02,
    "units": dict(ROBOT_UNITS),
    "provenance": PROVENANCE,
}


def sagittal(phi_poly=(0.21,), *, model="jm", l_m=0.18):
    """A ``sagittal_weight`` dict (``armweight identify``)."""
    return {
        "schema_version": 1,
        "kind": "sagittal_weight",
        "model": model,
        "m_eq_kg": 1.93,
        "phi_rad": phi_poly[0],
        "phi_order": len(phi_poly) - 1,
        "phi_poly_rad": list(phi_poly),
        "l_m": l_m,
        "g_m_s2": 9.80665,
        "units": dict(SAGITTAL_UNITS),
        "provenance": PROVENANCE,
    }


def feedforward(*, ffcm=True):
    """A ``feedforward`` dict (``armweight learn-ff``); ``ffcm=False``: the FFTF stage only."""
    return {
        "schema_version": 1,
        "kind": "feedforward",
        "stage": "ffcm" if ffcm else "fftf",
        "fftf": {"slope": 0.2, "intercept_N": 0.4},
        "ffcm": {"slope_N_rad": -1.7, "intercept_N": 0.8} if ffcm else None,
        "units": {
            "fftf": "torque = l_m * (slope * F_hat + intercept_N), F_hat in N",
            "ffcm": "torque = l_m * (slope_N_rad * q + intercept_N), q in rad",
        },
        "provenance": PROVENANCE,
    }


# ------------------------------------------------------------------------------ inputs


def sensed(q, dq, F):
    """Readings at a sensor's resolution: 1 µrad, 10 µrad/s, 1 mN (short, exact decimals)."""
    return tuple(
        np.array([round(float(v), decimals) for v in x])
        for x, decimals in ((q, 6), (dq, 5), (F, 3))
    )


def targets(law, q):
    """F̂(q) of the law at every angle [N]."""
    return np.array([law.target_force(float(v)) for v in q])


def sweep(law, rng, n):
    """q swept over [-1.5, 0.7] rad and back with jitter, independent random q̇, F = F̂ + noise."""
    q = -1.5 + 2.2 * (1.0 - np.abs(2.0 * np.arange(n) / n - 1.0)) + rng.uniform(-4e-3, 4e-3, n)
    dq = rng.uniform(-3.0, 3.0, n)
    return sensed(q, dq, targets(law, q) + rng.normal(0.0, 1.5, n))


def motion(law, rng, n, *, centre=-0.4, amplitude=1.1, period_s=4.0, error_N=0.8, noise_N=0.3):
    """A slow sine of q from its lowest point, q̇ its derivative, F = F̂ + a slow tracking
    error + noise."""
    t = DT * np.arange(n)
    w = 2.0 * math.pi / period_s
    q = centre - amplitude * np.cos(w * t)
    dq = amplitude * w * np.sin(w * t)
    F = targets(law, q) + error_N * np.sin(2.0 * math.pi * 0.7 * t) + rng.normal(0.0, noise_N, n)
    return sensed(q, dq, F)


def live(law, rng, n, **options):
    """Steady work around q = 0.1 rad: the background the fault cases inject into."""
    return motion(
        law, rng, n, **{"centre": 0.1, "amplitude": 0.3, "period_s": 2.0, "error_N": 0.3, **options}
    )


def random_inputs(rng, n, *, force_range, tail, tail_share):
    """Uniform q, q̇, F and dt over wide ranges; 2 % of F repeat the last one, 2 % are spikes
    beyond ``force_range``, 2 % of the steps (``tail_share`` in the last ``tail``) have a NaN or
    infinite q, q̇ or F."""
    q, dq = rng.uniform(-2.0, 1.0, n), rng.uniform(-20.0, 20.0, n)
    F, dt = rng.uniform(-120.0, 120.0, n), rng.uniform(0.5e-3, 1.5e-3, n)
    for k in np.flatnonzero(rng.random(n) < 0.02):
        F[k] = F[k - 1]
    spikes = np.flatnonzero(rng.random(n) < 0.02)
    size = np.where(rng.random(spikes.size) < 0.25, 1.0, rng.uniform(1.0, 80.0, spikes.size))
    F[spikes] = rng.choice([-1.0, 1.0], spikes.size) * force_range * size
    share = np.where(np.arange(n) < n - tail, 0.02, tail_share)
    for k in np.flatnonzero(rng.random(n) < share):
        (q, dq, F)[rng.integers(3)][k] = rng.choice([math.nan, math.inf, -math.inf])
    return q, dq, F, dt


# ------------------------------------------------------------------------------ the cases

CASES = []


def case(name, law, description, inputs, *, params=None, ff=None, alpha=1.0, robot=ROBOT, **gains):
    """Register a case: ``inputs(law) -> (q, dq, F[, dt])``, then ``check(rows)`` on the
    columns of its CSV."""

    def register(check):
        record = {
            "case": name,
            "law": law,
            "params": params,
            "robot": robot,
            "ff": ff,
            "alpha": alpha,
            "gains": gains,
            "description": description,
        }
        CASES.append((record, inputs, check))
        return check

    return register


def modes(out, code):
    return int(np.count_nonzero(out["mode"] == code))


def first(out, code):
    return int(np.argmax(out["mode"] == code))


def only_normal(out):
    assert modes(out, HOLDING) == modes(out, FALLBACK) == 0
    assert np.all(np.isfinite(out["target"]))


def fallback_from(out, step, holding):
    """The case holds for ``holding`` steps in all, falls back at ``step`` and stays there."""
    assert first(out, FALLBACK) == step, first(out, FALLBACK)
    assert np.all(out["mode"][step:] == FALLBACK)
    assert modes(out, HOLDING) == holding, modes(out, HOLDING)


def inject(inputs, *changes):
    """Copies of (q, dq, F) with ``(column, steps, value)`` changes; value may be an array."""
    columns = [np.array(x) for x in inputs]
    for column, steps, value in changes:
        columns[("q", "dq", "F").index(column)][steps] = value
    return tuple(columns)


BASIC = (
    ("transparent", "transparent", None, None, 1.0, "F̂ ≡ 0 over V(14); params not needed"),
    ("bc", "bc", sagittal(), feedforward(), 1.0, "V(13), constant φ_h; ff given and ignored"),
    ("fftf", "fftf", sagittal(), feedforward(), 1.0, "V(15): the FFCM line is ignored"),
    ("ffcm", "ffcm", sagittal(), feedforward(), 1.0, "V(17), both feedforward lines"),
    ("ffcm_alpha05", "ffcm", sagittal(), feedforward(), 0.5, "V(17) at support level α = 0.5"),
    ("bc_phi_poly2", "bc", sagittal((0.21, 0.05, -0.03)), None, 1.0, "φ_h(q) of order 2"),
)
for _name, _law, _params, _ff, _alpha, _what in BASIC:
    case(
        _name,
        _law,
        f"{_what}. 2000 steps: q swept over [-1.5, 0.7] rad and back with jitter, independent "
        "random q̇ in ±3 rad/s, F = F̂ + 1.5 N noise; normal mode throughout.",
        lambda law: sweep(law, np.random.default_rng(1), 2000),
        params=_params,
        ff=_ff,
        alpha=_alpha,
    )(only_normal)

SMOOTH = (
    ("transparent", sagittal(), None, {}, "params given and ignored"),
    ("bc", sagittal(model="nojm", phi_poly=(0.0,)), None, {}, "a 'nojm' file (φ_h ≡ 0)"),
    ("fftf", sagittal(), feedforward(ffcm=False), {}, "an FFTF-stage ff file (ffcm: null)"),
    ("ffcm", sagittal(l_m=None), feedforward(), {"lever_m": 0.2}, "l_m null, lever_m=0.2"),
)
for _law, _params, _ff, _gains, _what in SMOOTH:
    case(
        f"smooth_{_law}",
        _law,
        f"Realistic movement for {_law}, {_what}. 4000 steps: q = -0.4 - 1.1 cos(2πt/4 s) "
        "over [-1.5, 0.7] rad, q̇ its derivative, F = F̂ + a 0.8 N tracking error at 0.7 Hz "
        "+ 0.3 N noise, at a sensor's resolution; normal mode throughout.",
        lambda law: motion(law, np.random.default_rng(2), 4000),
        params=_params,
        ff=_ff,
        **_gains,
    )(only_normal)


def _nonfinite(law):
    mixed = np.random.default_rng(4).choice([math.nan, math.inf, -math.inf], 40)
    return inject(
        live(law, np.random.default_rng(3), 3000),
        ("q", 0, 1.5e308),  # finite, but the FFCM term overflows: a non-finite output
        ("q", 500, math.nan),
        ("dq", [800, 801, 802], [math.inf, -math.inf, math.nan]),
        ("F", [1100, 1101, 1102], [math.inf, -math.inf, math.nan]),
        ("q", slice(1300, 1310), math.nan),
        ("dq", slice(1500, 1520), mixed[:20]),
        ("F", slice(1520, 1540), mixed[20:]),
        ("F", slice(2000, None), math.nan),
        ("q", slice(2500, 2510), math.nan),
    )


@case(
    "fault_nonfinite",
    "ffcm",
    "NaN and ±inf inputs. 3000 steps of steady work around q = 0.1 rad: step 0 a finite q "
    "(1.5e308) whose FFCM term overflows (non-finite output), step 1 the jump back from it; "
    "single NaN q, inf/-inf/NaN q̇ and F, a burst of 10 NaN q and one of 40 mixed non-finite "
    "q̇ and F (from steps 1300 and 1500), each ridden through in holding mode, the fault count "
    "leaking back to 0 before step 2000; from step 2000 F is NaN for good: 50 "
    "steps held, then the zero fallback from step 2050 (with NaN q in it) to the end.",
    _nonfinite,
    params=sagittal(),
    ff=feedforward(),
)
def _nonfinite_check(out):
    fallback_from(out, 2050, 1 + 1 + 1 + 3 + 3 + 10 + 40 + 50)
    assert out["mode"][2] == NORMAL and out["mode"][1999] == NORMAL
    assert out["tau"][-1] == 0.0


def _spike(law):
    return inject(
        live(law, np.random.default_rng(5), 2500),
        ("F", 300, 500.0),
        ("F", [600, 601, 602], [130.0, -130.0, 129.999]),
        ("F", slice(900, 920), 1e4),
        ("F", slice(1500, None), -140.0),
    )


@case(
    "fault_spike",
    "bc",
    "Force readings at or beyond force_range = 130 N. 2500 steps of steady work: a single "
    "500 N spike, readings of exactly ±130 N (faults: a saturated sensor reads its range) and "
    "129.999 N (not a fault, it saturates the output), a burst of 20 readings of 1e4 N, all "
    "ridden through; from step 1500 the sensor reads -140 N for good: 50 steps held, then the "
    "zero fallback from step 1550.",
    _spike,
    params=sagittal(),
)
def _spike_check(out):
    fallback_from(out, 1550, 1 + 2 + 20 + 50)
    assert out["mode"][602] == NORMAL and out["saturated"][602] == 1


def _stuck(law):
    inputs = live(law, np.random.default_rng(6), 2500)
    return inject(
        inputs,
        ("F", slice(300, 450), inputs[2][300]),
        ("F", slice(1000, None), inputs[2][1000]),
    )


@case(
    "fault_stuck",
    "fftf",
    "A frozen force reading, stuck_samples = 200. 2500 steps of steady work: F frozen for 150 "
    "steps from step 300 (shorter than stuck_samples: no fault), then frozen for good from "
    "step 1000: the fault from step 1200 (200 repeats), 50 steps held, then the zero fallback "
    "from step 1250.",
    _stuck,
    params=sagittal(),
    ff=feedforward(),
    stuck_samples=200,
)
def _stuck_check(out):
    fallback_from(out, 1250, 50)
    assert first(out, HOLDING) == 1200


def _jump(law):
    q, dq, F = live(law, np.random.default_rng(7), 2500)
    slip = np.zeros(q.size)  # what the encoder adds to the true angle [rad]
    slip[300:] += 0.1
    slip[600] += 0.5
    slip[1201:] += 0.05
    slip[1300:] += 0.1
    slip[1601::2] += 0.5
    return inject((q + slip, dq, F), ("q", 1200, math.nan), ("F", 1300, math.nan))


@case(
    "fault_jump",
    "bc",
    "Angle jumps beyond max_speed·dt = 0.02 rad. 2500 steps of steady work: a lasting 0.1 rad "
    "slip at step 300 (one fault), a one-sample 0.5 rad glitch at step 600 (two faults: there "
    "and back), a NaN q at step 1200 followed by a 0.05 rad jump from the last finite q (one "
    "more fault), a NaN F at step 1300 while q slips by 0.1 rad (the slip is not counted "
    "again at 1301: q is the reference whatever else failed); from step 1601 a 0.5 rad glitch "
    "every other period: every step is a jump, 50 held, then the zero fallback from step 1651.",
    _jump,
    params=sagittal(),
)
def _jump_check(out):
    fallback_from(out, 1651, 1 + 2 + 1 + 1 + 1 + 50)
    assert out["mode"][1301] == NORMAL and out["mode"][1202] == NORMAL


@case(
    "fault_intermittent",
    "ffcm",
    "Intermittent faults. 3000 steps of steady work: for 1500 steps a NaN F one period in "
    "fifty (a rare glitch, always ridden through); from step 1500 a NaN F every other period: "
    "the fault count leaks by 0.1 per good sample only, so the law reaches the zero fallback.",
    lambda law: inject(
        live(law, np.random.default_rng(8), 3000),
        ("F", slice(25, 1500, 50), math.nan),
        ("F", slice(1501, None, 2), math.nan),
    ),
    params=sagittal(),
    ff=feedforward(),
)
def _intermittent_check(out):
    head = out["mode"][:1500]
    assert np.count_nonzero(head == FALLBACK) == 0 and np.count_nonzero(head == HOLDING) == 30
    assert out["mode"][-1] == FALLBACK and np.all(out["mode"][first(out, FALLBACK) :] == FALLBACK)


def _sustained(law):
    return inject(
        motion(law, np.random.default_rng(9), 3000, period_s=3.0),
        ("F", slice(500, None), math.nan),
        ("q", [1000, 1500, 1501, 1502, 2000], math.nan),
        ("dq", 2500, math.inf),
    )


SUSTAINED = (
    "3000 steps of a slow movement over [-1.5, 0.7] rad (period 3 s); from step 500 F is NaN "
    "for good: hold_samples = 20 steps held, then the fallback from step 520, with NaN q at "
    "steps 1000, 1500-1502 and 2000 and an infinite q̇ at 2500; rate_limit = 200 N·m/s."
)


def _transparent_check(out):
    fallback_from(out, 520, 20)
    q = out["q"][-1]
    assert abs(out["tau"][-1] - (2.07 * math.cos(q) - 0.17 * math.sin(q))) < 1e-12
    assert out["saturated"][1000] == 1 and abs(out["tau"][999] - out["tau"][1000] - 0.2) < 1e-12


def _zero_check(out):
    fallback_from(out, 520, 20)
    assert np.all(out["tau"][600:] == 0.0)


FALLBACKS = {
    "transparent": (
        "The transparent fallback: the robot's own compensation a cos q + b sin q (q̇ taken as "
        "0), reached at the rate limit, and the torque ramps towards 0 while q or q̇ is "
        "non-finite.",
        _transparent_check,
    ),
    "zero": ("The zero fallback: the torque ramps to 0 at the rate limit and stays.", _zero_check),
}
for _fallback, (_what, _check) in FALLBACKS.items():
    case(
        f"fallback_{_fallback}",
        "bc",
        f"{_what} {SUSTAINED}",
        _sustained,
        params=sagittal(),
        hold_samples=20,
        rate_limit=200.0,
        fallback=_fallback,
    )(_check)


def _saturation(law):
    q, dq, F = live(law, np.random.default_rng(10), 4000, error_N=0.0, noise_N=0.02)
    noise = np.random.default_rng(11).normal(0.0, 0.1, 4000)
    F[:1000], F[1000:2000] = -80.0 + noise[:1000], 60.0 + noise[1000:2000]
    F[2000:3000] = np.linspace(-80.0, 60.0, 1000) + noise[2000:3000]
    return sensed(q, dq, F)


@case(
    "saturation",
    "bc",
    "Torque and rate saturation and anti-windup: ki = 5, torque_limit = 3 N·m, rate_limit = "
    "50 N·m/s. 4000 steps at q around 0.1 rad: F = -80 N for 1 s (the output climbs at the "
    "rate limit and is pinned at +3 N·m), +60 N for 1 s (rate-limited down to -3 N·m), a ramp "
    "from -80 to +60 N over 1 s (the error changes sign while the output is saturated: the "
    "integral grows only when it pulls the output off the limit), then F = F̂ + noise "
    "(recovery, unsaturated).",
    _saturation,
    params=sagittal(),
    ki=5.0,
    torque_limit=3.0,
    rate_limit=50.0,
)
def _saturation_check(out):
    only_normal(out)
    sat = out["saturated"] == 1
    pinned = sat & (np.abs(out["tau"]) == 3.0)
    assert np.count_nonzero(pinned) > 500 and np.count_nonzero(sat & ~pinned) > 50
    grew = np.diff(out["integral"], prepend=0.0) != 0.0
    assert np.count_nonzero(sat & grew) > 0 and np.count_nonzero(sat & ~grew) > 1000
    assert not np.any(sat[3200:])


@case(
    "random",
    "ffcm",
    "Fuzz mixing everything: 20000 steps of uniform q in [-2, 1] rad, q̇ in ±20 rad/s, F in "
    "±120 N and dt in [0.5, 1.5] ms; 2 % of F repeat the previous one, 2 % are spikes at or "
    "beyond ±force_range, 2 % of the steps have a NaN or ±inf q, q̇ or F; max_speed = 4000 "
    "rad/s makes some q steps angle jumps. Holding and normal alternate, the output is often "
    "torque- or rate-limited; in the last 2000 steps 30 % of the inputs are non-finite and the "
    "law reaches the transparent fallback. α = 0.8, coulomb_velocity_rad_s = 0.05.",
    lambda law: random_inputs(
        np.random.default_rng(12), 20000, force_range=130.0, tail=2000, tail_share=0.3
    ),
    params=sagittal(),
    robot={**ROBOT, "coulomb_velocity_rad_s": 0.05},
    ff=feedforward(),
    alpha=0.8,
    max_speed=4000.0,
    rate_limit=20000.0,
    fallback="transparent",
)
def _random_check(out):
    start = first(out, FALLBACK)
    assert 18000 < start < 18500 and np.all(out["mode"][start:] == FALLBACK)
    head = out["mode"][:18000]
    assert np.count_nonzero(head == HOLDING) > 300 and np.count_nonzero(head == NORMAL) > 15000
    normal = out["mode"] == NORMAL
    assert 0.1 < np.mean(out["saturated"][normal]) < 0.9


# ------------------------------------------------------------------------------ writing


def text(x) -> str:
    """A CSV number: the shortest repr that reads back to the same double; nan, inf, -inf."""
    return repr(float(x))


def write_csv(path, rows, columns, codes):
    lines = [",".join(columns)]
    for values in zip(*(rows[c] for c in columns), strict=True):
        lines.append(
            ",".join(
                str(int(v)) if c in codes else text(v) for c, v in zip(columns, values, strict=True)
            )
        )
    path.write_text("\n".join(lines) + "\n", encoding="ascii")


def same_bits(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.kind == "f":
        return a.shape == b.shape and np.array_equal(a.view(np.int64), b.view(np.int64))
    return np.array_equal(a, b)


def git(*args) -> str:
    done = subprocess.run(["git", *args], cwd=ROOT, check=True, capture_output=True, text=True)
    return done.stdout.strip()


def implementation(rev) -> str:
    """The commit ``rev`` names, once the armweight this process imports is checked to be that
    commit's ``src/armweight`` file for file, and pure Python (no native core)."""
    import armweight

    package = Path(armweight.__file__).resolve().parent
    commit = git("rev-parse", "--verify", f"{rev}^{{commit}}")
    stored = {}
    for line in git("ls-tree", "-r", commit, "--", "src/armweight").splitlines():
        meta, path = line.split("\t")
        stored[Path(path).relative_to("src/armweight").as_posix()] = meta.split()[2]
    local = sorted(
        p.relative_to(package).as_posix()
        for p in package.rglob("*")
        if p.is_file() and "__pycache__" not in p.parts
    )
    hashes = git("hash-object", *(str(package / p) for p in local)).splitlines()
    differ = sorted(
        {p for p, h in zip(local, hashes, strict=True) if stored.get(p) != h}
        | (stored.keys() - set(local))
    )
    if differ:
        sys.exit(
            f"{package} is not {rev} ({commit[:12]}): {', '.join(differ[:5])} differ. Generate "
            "from a clean export of the commit, as tests/data/law_vectors/README.md shows"
        )
    return commit


def native_loaded() -> list:
    return sorted(name for name in sys.modules if name.startswith("armweight._"))


README = """\
# Control-law test vectors

The reference behaviour of the weight-support control laws (`make_law`: `transparent`, `bc`,
`fftf`, `ffcm`, with their safety: anti-windup, torque and rate limits, holding and fallback
modes), frozen as inputs and outputs of every control step (issue 12). They are **the
reference for the native (C++) core**: its tests and `tests/test_law_vectors.py` replay them,
and an implementation is right when it gives the same outputs, to rtol 1e-12 / atol 1e-12 for
the torque, the target force and the integral and exactly for the mode and saturation codes.

Generated by `generate.py` from the Python implementation (`src/armweight/control/laws.py`,
`factory.py`, `src/armweight/models/robot.py` and what they import) at commit

    {commit}

`generate.py` refuses to run unless the `armweight` it imports is that commit's
`src/armweight`, file for file, with no native module loaded. To regenerate (only on a
deliberate change of the reference behaviour, said so in the commit), export the commit and
keep the venv's site hooks (an editable install) from putting the working tree first:

```sh
rev={commit}
mkdir -p /tmp/aw && git archive $rev src | tar -x -C /tmp/aw
site=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_path("purelib"))')
PYTHONPATH=/tmp/aw/src:$site .venv/bin/python -S tests/data/law_vectors/generate.py --commit $rev
```

In a clean checkout of the commit, `.venv/bin/python tests/data/law_vectors/generate.py` is
enough. The output is deterministic (seeded `numpy.random.default_rng`): the same commit
rewrites the same bytes.

## Files

Each case is a pair:

- `<case>.json`: `case`, `law` (a `make_law` name), `params` (a `sagittal_weight` dict as
  `armweight identify` writes it, or `null`), `robot` (a `robot_dynamics` dict, `armweight
  identify-robot`), `ff` (a `feedforward` dict, `armweight learn-ff`, or `null`), `alpha`,
  `gains` (the `make_law` keyword options, e.g. `kp`, `ki`, `torque_limit`, `rate_limit`,
  `max_speed`, `stuck_samples`, `hold_samples`, `fallback`, `lever_m`; absent ones take
  `ForceLaw`'s defaults: kp 0.3, ki 0.005, torque_limit 20 N·m, rate_limit 2000 N·m/s,
  force_range 130 N, max_speed 20 rad/s, stuck_samples 250, hold_samples 50, fallback
  "zero") and `description` (what the case exercises). The law is
  `make_law(law, params=params, robot=robot, ff=ff, alpha=alpha, **gains)`. The parameter
  dicts hold what `make_law` reads plus the common fields (`schema_version`, `kind`, `units`,
  a fixture `provenance`); the statistics of a real identification (`ci95`, `fit`, `poses`,
  ...) are left out. Some cases give a file the law must ignore (`ff` for `bc`, `params` for
  `transparent`, the FFCM line for `fftf`).
- `<case>.csv`: a header, then one row per control step, starting from a freshly built law
  (below). `conftest.py` keeps pytest from importing `generate.py` as a test module.

| column | unit | meaning |
| --- | --- | --- |
| `q` | rad | input: joint angle |
| `dq` | rad/s | input: joint velocity |
| `F` | N | input: interaction force |
| `dt` | s | input: control period |
| `tau` | N·m | output: the torque `step(q=, dq=, F=, dt=)` returned |
| `mode` | - | output: `mode_code` after the step, 0 normal, 1 holding, 2 fallback |
| `saturated` | - | output: `saturated` after the step, 0 or 1 |
| `target` | N | output: `last_target`, F̂ of the last normal step (`nan` before the first) |
| `integral` | N·s | output: `integral`, the anti-windup integral of the force error |

Numbers are written as Python's `repr(float)`: the shortest decimal that reads back to the same
double (at most 17 significant digits), `nan`, `inf` and `-inf` spelled so; any correctly
rounding parser (`float`, `strtod`) recovers the doubles exactly. The inputs of most cases are
at a sensor's resolution (1 µrad, 10 µrad/s, 1 mN), so they read short; `random` uses full
doubles. `generate.py` reads every CSV back and checks each value bit for bit.

## Cases

Counts of the steps in each mode, and of the steps whose output was limited (`saturated`);
`generate.py` checks that each case reaches the modes it is meant to (the first fallback step,
the number of steps held, ...), see its `check` functions.

| case | law | steps | normal | holding | fallback | first fallback | saturated | CSV bytes |
| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |
{table}
| total | | {steps} | | | | | | {size} |

{descriptions}
"""


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--commit", default="HEAD", help="the commit the imported armweight is (default HEAD)"
    )
    head = implementation(parser.parse_args().commit)
    sys.path.insert(0, str(ROOT / "tests"))
    from test_law_vectors import CODES, COLUMNS, INPUTS, build_law, read_vectors, replay

    computed = []  # every case is stepped and checked before any file is written
    for record, inputs, check in CASES:
        columns = [np.asarray(x, dtype=float) for x in inputs(build_law(record))]
        if len(columns) == 3:
            columns.append(np.full(columns[0].size, DT))
        rows = dict(zip(INPUTS, columns, strict=True))
        rows.update(replay(build_law(record), *columns))
        check(rows)
        computed.append((record, rows))
    table, descriptions, steps, size = [], [], 0, 0
    for record, rows in computed:
        name = record["case"]
        (HERE / f"{name}.json").write_text(
            json.dumps(record, indent=2, allow_nan=False, ensure_ascii=False) + "\n",
            encoding="utf-8",
        )
        csv_path = HERE / f"{name}.csv"
        write_csv(csv_path, rows, COLUMNS, CODES)
        back = read_vectors(csv_path)
        bad = [c for c in COLUMNS if not same_bits(back[c], rows[c])]
        assert not bad, f"{name}: {bad} do not read back bit for bit"
        n, mode = rows["q"].size, rows["mode"]
        fell = np.flatnonzero(mode == FALLBACK)
        counts = [np.count_nonzero(mode == code) for code in (NORMAL, HOLDING, FALLBACK)]
        table.append(
            f"| `{name}` | {record['law']} | {n} | {' | '.join(map(str, counts))} | "
            f"{fell[0] if fell.size else '-'} | {np.count_nonzero(rows['saturated'])} | "
            f"{csv_path.stat().st_size} |"
        )
        descriptions.append(
            textwrap.fill(f"- `{name}`: {record['description']}", 100, subsequent_indent="  ")
        )
        steps, size = steps + n, size + csv_path.stat().st_size
        print(table[-1])
    loaded = native_loaded()
    assert not loaded, f"the vectors must come from the Python laws, but {loaded} were loaded"
    (HERE / "README.md").write_text(
        README.format(
            commit=head,
            table="\n".join(table),
            steps=steps,
            size=size,
            descriptions="\n".join(descriptions),
        ),
        encoding="utf-8",
    )
    print(f"{len(CASES)} cases, {steps} steps, {size / 1e6:.2f} MB of CSV, commit {head}")


if __name__ == "__main__":
    main()
