"""Control laws V(12)–V(17), their safety, make_law, and the robot identification V(14)."""

import json
import math
import re

import numpy as np
import pandas as pd
import pytest

from armweight import ArmweightError, IdentificationError
from armweight.cli import main
from armweight.control import (
    Feedforward,
    ForceLaw,
    RobotCompensation,
    SupportModel,
    make_law,
)
from armweight.identify.robot import identify_robot
from armweight.models import interaction_force, phi_of_q
from armweight.sim.able import AbleRobot
from armweight.sim.protocols import simulate_robot_excitation

ROBOT = RobotCompensation(
    inertia_kgm2=0.04, gravity_cos_Nm=2.0, gravity_sin_Nm=-0.17, coulomb_Nm=0.05,
    viscous_Nms_rad=0.04,
)  # fmt: skip
SUPPORT = SupportModel(m_eq_kg=1.93, phi_poly_rad=(0.21, 0.05), lever_m=0.18)
FF = Feedforward(fftf_slope=0.2, fftf_intercept_N=0.4, ffcm_slope_N_rad=-1.7, ffcm_intercept_N=0.8)
DT = 1e-3


def _fresh(**options):
    options.setdefault("rate_limit", 1e9)  # the formula tests look at one step from rest
    return ForceLaw(ROBOT, SUPPORT, FF, **options)


def test_target_force_is_v12_over_l():
    law = _fresh(alpha=0.6)
    for q in (-1.2, -0.3, 0.0, 0.5):
        expected = 0.6 * interaction_force(q, 1.93, phi_of_q(q, (0.21, 0.05)))
        assert law.target_force(q) == pytest.approx(float(expected), rel=1e-12)


@pytest.mark.parametrize("name", ["bc", "fftf", "ffcm"])
def test_one_step_is_v13_plus_the_feedforward_terms(name):
    feedforward = {"bc": None, "fftf": Feedforward(0.2, 0.4), "ffcm": FF}[name]
    law = ForceLaw(ROBOT, SUPPORT, feedforward, kp=0.3, ki=0.005, rate_limit=1e9)
    q, dq, F = 0.2, 0.5, 12.0
    F_hat = law.target_force(q)
    # V(13): k_p e + k_i ∫e + τ_comp without inertia; V(15) and V(16) in force units × l.
    expected = (
        0.3 * (F_hat - F)
        + 0.005 * (F_hat - F) * DT
        + 2.0 * math.cos(q) - 0.17 * math.sin(q) + 0.05 * math.tanh(dq / 0.02) + 0.04 * dq
    )  # fmt: skip
    if name in ("fftf", "ffcm"):
        expected += 0.18 * (0.2 * F_hat + 0.4)
    if name == "ffcm":
        expected += 0.18 * (-1.7 * q + 0.8)
    assert law.step(q=q, dq=dq, F=F, dt=DT) == pytest.approx(expected, rel=1e-12)


def test_the_integral_does_not_wind_up_in_saturation():
    law = _fresh(ki=5.0, torque_limit=3.0)
    noise = np.random.default_rng(2).normal(0.0, 0.1, 5020)  # a live sensor is never frozen
    for k in range(5000):  # 5 s pinned against the limit by a 100 N error
        tau = law.step(q=0.0, dq=0.0, F=-80.0 + noise[k], dt=DT)
    assert tau == 3.0 and law.saturated and law.mode == "normal"
    stuck = law.integral
    for k in range(20):
        law.step(q=0.0, dq=0.0, F=-80.0 + noise[5000 + k], dt=DT)
    assert law.integral == stuck
    # Once the error reverses, the output leaves the limit at once, not after unwinding.
    assert law.step(q=0.0, dq=0.0, F=60.0, dt=DT) < 3.0


def test_torque_and_rate_limits_hold_for_any_input():
    rng = np.random.default_rng(0)
    law = ForceLaw(ROBOT, SUPPORT, FF, torque_limit=8.0, rate_limit=500.0)
    previous = 0.0
    for _ in range(20000):
        q, dq = rng.uniform(-1.5, 0.7), rng.normal(0, 3)
        F = rng.choice([rng.normal(10, 30), np.nan, np.inf, 1e4, -1e4])
        tau = law.step(q=q, dq=dq, F=F, dt=DT)
        assert math.isfinite(tau) and abs(tau) <= 8.0
        assert abs(tau - previous) <= 500.0 * DT + 1e-12
        previous = tau


def _run(law, forces, angles=None):
    angles = angles if angles is not None else [0.1] * len(forces)
    out = []
    for q, F in zip(angles, forces, strict=True):
        out.append((law.step(q=q, dq=0.0, F=F, dt=DT), law.mode, law.reason))
    return out


def _steady(law, n=300):
    rng = np.random.default_rng(1)
    return _run(law, list(18.0 + 0.1 * rng.standard_normal(n)))


@pytest.mark.parametrize(
    ("fault", "reason"),
    [
        ("nan", "non-finite"),
        ("spike", "range"),
        ("stuck", "frozen"),
        ("jump", "angle jump"),
    ],
)
def test_faults_hold_then_fall_back_and_say_why(fault, reason):
    law = _fresh(hold_samples=50, stuck_samples=200, rate_limit=2000.0)
    last = _steady(law)[-1][0]
    n = 400
    forces, angles = [18.0] * n, [0.1] * n
    if fault == "nan":
        forces = [math.nan] * n
    elif fault == "spike":
        forces = [500.0] * n
    elif fault == "jump":
        angles = [0.1 + 0.5 * (k % 2) for k in range(n)]  # encoder glitches, every period
    trace = _run(law, forces, angles)
    torques = np.array([t for t, _, _ in trace])
    assert np.all(np.isfinite(torques)) and np.all(np.abs(torques) <= 20.0)
    modes = [m for _, m, _ in trace]
    assert "holding" in modes and modes[-1] == "fallback"
    assert reason in trace[-1][2]
    first_hold = modes.index("holding")
    # Holding keeps the last safe torque; the fallback ("zero") ramps to 0 at the rate limit.
    held = torques[first_hold : modes.index("fallback")]
    assert held.size == 50
    np.testing.assert_allclose(held, held[0])
    if fault in ("nan", "spike"):  # faulty from the first sample on
        assert held[0] == pytest.approx(last)
    assert torques[-1] == 0.0
    law.reset()
    assert law.mode == "normal"


def test_a_single_spike_is_ridden_through():
    law = _fresh(hold_samples=50)
    before = _steady(law)[-1][0]
    tau, mode, reason = _run(law, [500.0])[0]
    assert mode == "holding" and "range" in reason and tau == before
    assert _run(law, [18.0])[0][1] == "normal"


def test_the_transparent_fallback_keeps_compensating_the_robot():
    law = _fresh(hold_samples=5, fallback="transparent")
    _steady(law)
    trace = _run(law, [math.nan] * 3000)
    assert trace[-1][1] == "fallback"
    assert trace[-1][0] == pytest.approx(ROBOT.torque(0.1, 0.0), abs=1e-9)


# ------------------------------------------------------------------------------ make_law


def _files(tmp_path):
    params = {
        "schema_version": 1, "kind": "sagittal_weight", "model": "jm", "m_eq_kg": 1.93,
        "phi_rad": 0.21, "phi_poly_rad": [0.21], "l_m": 0.18, "g_m_s2": 9.80665,
        "provenance": {},
    }  # fmt: skip
    robot = {"schema_version": 1, "kind": "robot_dynamics", **ROBOT.to_dict(), "provenance": {}}
    ff = {
        "schema_version": 1, "kind": "feedforward", "stage": "ffcm",
        "fftf": {"slope": 0.2, "intercept_N": 0.4},
        "ffcm": {"slope_N_rad": -1.7, "intercept_N": 0.8}, "provenance": {},
    }  # fmt: skip
    paths = {}
    for name, content in (("params", params), ("robot", robot), ("ff", ff)):
        paths[name] = tmp_path / f"{name}.json"
        paths[name].write_text(json.dumps(content))
    return paths


def _read_by(name, files) -> dict:
    """The files law ``name`` reads (make_law refuses the others)."""
    return {
        "params": None if name == "transparent" else files["params"],
        "robot": files["robot"],
        "ff": files["ff"] if name in ("fftf", "ffcm", "ffdyn") else None,
    }


@pytest.mark.parametrize("name", ["transparent", "bc", "fftf", "ffcm"])
def test_make_law_builds_every_law_from_files(tmp_path, name):
    f = _files(tmp_path)
    law = make_law(name, **_read_by(name, f), alpha=0.5, kp=0.2)
    assert law.name == name and law.kp == 0.2
    tau = law.step(q=0.1, dq=0.0, F=5.0, dt=DT)
    assert math.isfinite(tau)
    if name == "transparent":
        assert law.target_force(0.1) == 0.0
    else:
        assert law.target_force(0.1) == pytest.approx(
            0.5 * float(interaction_force(0.1, 1.93, 0.21))
        )
    assert (law.feedforward is not None) == (name in ("fftf", "ffcm"))
    if name == "fftf":
        assert law.feedforward.ffcm_slope_N_rad == 0.0


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"name": "pid"}, "unknown law"),
        ({"name": "bc", "robot": None}, "robot= is required"),
        ({"name": "bc", "params": None}, "needs params="),
        ({"name": "fftf", "ff": None}, "needs ff="),
        ({"name": "bc", "gain": 3}, "unknown option"),
        ({"name": "bc", "alpha": 1.5}, r"^settings\.alpha = 1\.5: must be in \[0, 1\]"),
        # A file the law does not read, as the core's make_law refuses it.
        ({"name": "bc", "ff": "ff"}, "law 'bc' takes no feedforward file"),
        ({"name": "transparent", "ff": "ff"}, "law 'transparent' takes no weight parameters"),
        ({"name": "transparent", "params": "params"}, "law 'transparent' takes no weight"),
    ],
)
def test_make_law_refuses_what_cannot_work(tmp_path, kwargs, needle):
    f = _files(tmp_path)
    name = kwargs["name"]
    arguments = {**_read_by(name, f), **kwargs}
    for key in ("params", "ff"):
        if arguments.get(key) == key:  # the file, given to a law that does not read it
            arguments[key] = f[key]
    with pytest.raises(ArmweightError, match=needle) as caught:
        make_law(**arguments)
    assert "\n" not in str(caught.value)


def test_ffcm_needs_both_lines(tmp_path):
    f = _files(tmp_path)
    ff = json.loads(f["ff"].read_text())
    ff["fftf"] = None
    with pytest.raises(ArmweightError, match="both"):
        make_law("ffcm", params=f["params"], robot=f["robot"], ff=ff)


# ------------------------------------------------------------------------------ V(14)


def _v14_run(seed, duration=60.0, noise=0.02):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 1e-3)
    q = -0.4 + 0.9 * np.sin(0.7 * t) * np.cos(0.23 * t) + 0.2 * np.sin(2.9 * t + 1.0)
    dq = np.gradient(q, t)
    ddq = np.gradient(dq, t)
    tau = 0.04 * ddq + 2.0 * np.cos(q) - 0.17 * np.sin(q) + 0.05 * np.tanh(dq / 0.02) + 0.04 * dq
    # Correlated torque noise: white through a 10 Hz low-pass.
    kernel = np.exp(-np.arange(200) / 16.0)
    colored = np.convolve(rng.standard_normal(t.size), kernel / np.linalg.norm(kernel), "same")
    return t, q, tau + noise * colored


def test_robot_identification_recovers_v14_from_exact_data():
    t, q, tau = _v14_run(0)
    fit = identify_robot(t, q, tau)
    truth = [0.04, 2.0, -0.17, 0.05, 0.04]
    np.testing.assert_allclose(fit.table["value"], truth, rtol=0.03, atol=2e-3)
    assert fit.r2 > 0.99


def test_robot_identification_intervals_cover_the_truth():
    truth = np.array([0.04, 2.0, -0.17, 0.05, 0.04])
    hits = np.zeros(5)
    for seed in range(20):
        fit = identify_robot(*_v14_run(seed, noise=0.2))
        hits += (fit.table["ci_low"] <= truth) & (truth <= fit.table["ci_high"])
    assert np.all(hits >= 15), hits


def test_robot_identification_on_the_simulated_robot():
    robot = AbleRobot()
    rec = simulate_robot_excitation(robot, seed=1)
    fit = identify_robot(rec.t, rec.q, rec.data["tau_motor"].to_numpy())
    g = 9.80665
    # The robot alone carries its link and the clamped slider with the sensor's tool side.
    parked = robot.slider_mass_kg + robot.tool_mass_kg
    a = g * (robot.link_mass_kg * robot.link_com_m + parked * 0.15)
    b = -g * (robot.link_mass_kg * robot.link_com_normal_m + parked * robot.rail_offset_m)
    inertia = (
        robot.link_inertia_kgm2 + robot.rotor_inertia_kgm2
        + robot.link_mass_kg * (robot.link_com_m**2 + robot.link_com_normal_m**2)
        + parked * (0.15**2 + robot.rail_offset_m**2)
    )  # fmt: skip
    comp = fit.compensation
    assert comp.gravity_cos_Nm == pytest.approx(a, rel=0.01)
    assert comp.gravity_sin_Nm == pytest.approx(b, rel=0.02)
    assert comp.inertia_kgm2 == pytest.approx(inertia, rel=0.05)
    # MuJoCo's dry friction is not exactly tanh + viscous: compare the friction torque itself.
    for speed in (0.5, 1.0, 2.0):
        truth = robot.coulomb_Nm + robot.viscous_Nms_rad * speed
        assert comp.torque(0.0, speed) - comp.torque(0.0, 0.0) == pytest.approx(truth, rel=0.15)


def test_robot_identification_refuses_a_poor_run():
    t = np.arange(0.0, 5.0, 1e-3)
    with pytest.raises(IdentificationError, match="too short"):
        identify_robot(t, 0.1 * np.sin(t), np.zeros_like(t))
    t = np.arange(0.0, 60.0, 1e-3)
    with pytest.raises(IdentificationError, match="does not"):
        identify_robot(t, np.zeros_like(t), np.ones_like(t))


def test_identify_robot_cli_writes_a_file_make_law_reads(tmp_path, capsys):
    run = tmp_path / "robot_run.csv"
    assert main(["simulate", "robot-excitation", "--duration", "40", "--out", str(run)]) == 0
    out = tmp_path / "robot.json"
    assert main(["identify-robot", str(run), "--out", str(out)]) == 0
    assert "gravity_cos_Nm" in capsys.readouterr().out
    law = make_law("transparent", robot=out)
    assert law.robot.gravity_cos_Nm == pytest.approx(2.0, rel=0.02)
    assert main(["identify-robot", str(tmp_path / "robot_run.json")]) == 2


def test_a_sensor_pinned_at_its_range_is_a_fault():
    law = _fresh(force_range=130.0)
    _steady(law)
    assert _run(law, [130.0])[0][1] == "holding"


def test_intermittent_faults_still_lead_to_the_fallback():
    law = _fresh(hold_samples=50)
    _steady(law)
    live = 18.0 + 0.1 * np.random.default_rng(4).standard_normal(5000)  # a live sensor
    trace = _run(law, [math.nan if k % 2 else live[k] for k in range(400)])
    assert trace[-1][1] == "fallback"
    # A rare glitch, one period in fifty, never does.
    law.reset()
    _steady(law)
    trace = _run(law, [math.nan if k % 50 == 0 else live[k] for k in range(5000)])
    assert "fallback" not in {m for _, m, _ in trace}


def test_the_rate_limit_counts_as_saturation_for_anti_windup():
    law = _fresh(ki=5.0, rate_limit=1.0)  # 1 N·m/s: the output crawls
    live = np.random.default_rng(3).normal(-50.0, 0.1, 2000)
    for F in live:
        law.step(q=0.0, dq=0.0, F=F, dt=DT)
    assert law.saturated
    assert abs(law.integral) < 1e-9  # nothing wound up while the output could not follow


@pytest.mark.parametrize(
    "broken",
    [
        {"support": SupportModel(m_eq_kg=math.nan)},
        {"support": SupportModel(m_eq_kg=-1.0)},
        {"support": SupportModel(m_eq_kg=1.93, offset_N=math.inf)},
        {"robot": RobotCompensation(coulomb_Nm=0.05, coulomb_velocity_rad_s=0.0)},
        {"feedforward": Feedforward(fftf_slope=math.inf)},
        {"lever_m": -0.18},  # would silently mean "the model's lever" in the core
        {"lever_m": math.nan},
    ],
)
def test_laws_refuse_parameters_that_would_give_nan(broken):
    arguments = {"robot": ROBOT, "support": SUPPORT, "feedforward": FF, **broken}
    with pytest.raises(ArmweightError):
        ForceLaw(**arguments)


def test_identify_robot_refuses_a_run_with_a_user(tmp_path, capsys):
    calib = tmp_path / "calib.csv"
    assert main(["synth-calibration", str(calib), "--poses", "4", "--hold", "1"]) == 0
    frame = pd.read_csv(calib).assign(tau_motor=0.0)
    frame.to_csv(calib, index=False)
    capsys.readouterr()
    assert main(["identify-robot", str(calib)]) == 2
    assert "robot alone" in capsys.readouterr().err


def test_identify_robot_does_not_replace_a_sidecar(tmp_path, capsys):
    other = tmp_path / "calib.json"
    other.write_text('{"sample_rate_hz": 1000}')
    run = tmp_path / "run.csv"
    assert main(["simulate", "robot-excitation", "--duration", "10", "--out", str(run)]) == 0
    assert main(["identify-robot", str(run), "--out", str(other)]) == 2
    assert "not a 'robot_dynamics' file" in capsys.readouterr().err
    assert other.read_text() == '{"sample_rate_hz": 1000}'


def test_the_native_weight_model_is_the_identifications_v7():
    # The law's V(7) (native) and the one the identification fits (numpy, with its Jacobian)
    # are the same function: a law tracks exactly the model that was identified.
    from armweight.models.sagittal import interaction_force, phi_of_q

    rng = np.random.default_rng(5)
    q = rng.uniform(-1.5, 0.7, 200)
    for coeffs in [(0.21,), (0.21, 0.05), (0.18, -0.04, 0.02)]:
        model = SupportModel(m_eq_kg=1.93, phi_poly_rad=coeffs, lever_m=0.18)
        native = np.array([model.force(x) for x in q])
        np.testing.assert_allclose(native, interaction_force(q, 1.93, phi_of_q(q, coeffs)),
                                   rtol=1e-14, atol=1e-13)  # fmt: skip


@pytest.mark.parametrize(
    ("tau", "needle"),
    [
        pytest.param(np.zeros, "constant (0 N·m on every sample)", id="zero-torque"),
        pytest.param(lambda shape: np.full(shape, 1.5), "constant (1.5 N·m", id="constant"),
    ],
)
def test_robot_identification_refuses_a_torque_that_cannot_identify_v14(tau, needle):
    # issue 14: an all-zero torque was fitted as inertia 0, R² 0 and written.
    t, q, _ = _v14_run(0)
    with pytest.raises(IdentificationError, match=re.escape(needle)):
        identify_robot(t, q, tau(t.shape))


def test_robot_identification_refuses_a_joint_that_barely_moves():
    t, q, tau = _v14_run(0)
    with pytest.raises(IdentificationError, match=r"does not move the joint enough \(0\.57°"):
        identify_robot(t, 1e-2 * (q - q.mean()) / np.ptp(q) - 0.3, tau)


def test_robot_identification_prints_a_readable_condition_number():
    # issue 14: a rank-deficient run printed "condition number 12345678901234567".
    t = np.arange(0.0, 60.0, 1e-3)
    q = -0.3 + t / 60.0  # a ramp: dq and tanh(dq/ω_C) are the same column, ddq is zero
    with pytest.raises(IdentificationError, match=r"condition number (\d\.\de[+]\d\d|inf)\)"):
        identify_robot(t, q, np.cos(q))


def test_identify_robot_cli_refuses_a_run_without_torque(tmp_path, capsys):
    t, q, _ = _v14_run(0)
    run = tmp_path / "flat.csv"
    pd.DataFrame({"t": t, "q": q, "tau_motor": 0.0}).to_csv(run, index=False)
    assert main(["identify-robot", str(run), "--out", str(tmp_path / "robot.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "motor torque is constant" in err, err
    assert not (tmp_path / "robot.json").exists()


def test_a_law_with_a_sensor_offset_sees_the_reading_minus_it(tmp_path):
    # An untared sensor reads F + b: the law told b must give, period for period, the torques
    # of the same law fed the user's force F by a tared sensor.
    from dataclasses import replace

    rng = np.random.default_rng(3)
    q = np.cumsum(rng.normal(0.0, 0.002, 600)) - 0.3
    F = np.asarray(interaction_force(q, 1.93, 0.21)) + rng.normal(0.0, 0.4, q.size)
    offset = 2.5
    tared = ForceLaw(ROBOT, SUPPORT, FF)
    untared = ForceLaw(ROBOT, replace(SUPPORT, offset_N=offset), FF)
    for k in range(q.size):
        expected = tared.step(q[k], 0.0, F[k], DT)
        assert untared.step(q[k], 0.0, F[k] + offset, DT) == pytest.approx(expected, abs=1e-12)
    # The file's offset_N reaches the law through make_law, and a file without it means 0.
    f = _files(tmp_path)
    params = json.loads(f["params"].read_text())
    assert "offset_N" not in params
    assert make_law("bc", params=f["params"], robot=f["robot"]).support.offset_N == 0.0
    f["params"].write_text(json.dumps({**params, "offset_N": offset}))
    assert make_law("bc", params=f["params"], robot=f["robot"]).support.offset_N == offset


def test_partial_support_lowers_the_target_while_moving_down_with_a_first_order_lag():
    # The share follows s_k = s_{k-1} + a (wanted - s_{k-1}), a = dt / (T + dt): after n periods
    # of moving down from 1, s_n = floor + (1 - floor)(1 - a)^n, exactly.
    floor, T = 0.25, 0.08
    law = _fresh(partial=True, partial_floor=floor, partial_time_s=T)
    a = DT / (T + DT)
    for n in range(1, 201):
        law.step(q=0.1, dq=-1.0, F=10.0, dt=DT)
        expected = floor + (1 - floor) * (1 - a) ** n
        assert law.share == pytest.approx(expected, rel=1e-12)
    assert law.last_target == pytest.approx(law.share * law.target_force(0.1), rel=1e-12)
    # Hysteresis: between -v and -v/2 it keeps reducing; above -v/2 it returns to full.
    share = law.share
    law.step(q=0.1, dq=-0.2, F=10.0, dt=DT)
    assert law.share < share
    for k in range(2000):  # a changing reading: 250 equal ones are a frozen sensor
        law.step(q=0.1, dq=0.0, F=10.0 + 1e-3 * (k % 7), dt=DT)
    assert law.mode == "normal"
    assert law.share == pytest.approx(1.0, abs=1e-9)
    # Upward and holding: full support throughout, the same torques as without the option.
    plain, partial = _fresh(), _fresh(partial=True)
    rng = np.random.default_rng(2)
    for dq in rng.uniform(-0.14, 2.0, 500):
        assert partial.step(q=0.2, dq=dq, F=12.0, dt=DT) == plain.step(q=0.2, dq=dq, F=12.0, dt=DT)
    assert partial.share == 1.0


def test_partial_support_stays_within_the_limits_and_refuses_bad_settings():
    law = ForceLaw(ROBOT, SUPPORT, FF, partial=True, partial_time_s=0.0)  # an abrupt switch
    previous = 0.0
    for k in range(2000):
        dq = -3.0 if (k // 100) % 2 else 3.0
        tau = law.step(q=0.3, dq=dq, F=5.0 + 1e-3 * (k % 7), dt=DT)
        assert math.isfinite(tau) and abs(tau) <= law.torque_limit
        assert abs(tau - previous) <= law.rate_limit * DT + 1e-12
        previous = tau
    for bad in ({"partial_floor": 1.5}, {"partial_speed_rad_s": 0.0},
                {"partial_time_s": -0.1}, {"partial_floor": math.nan}):  # fmt: skip
        (field,) = bad
        with pytest.raises(ArmweightError, match=rf"^settings\.{field} = .*: must be"):
            ForceLaw(ROBOT, SUPPORT, FF, partial=True, **bad)
    # The settings are checked only when the option is on.
    ForceLaw(ROBOT, SUPPORT, FF, partial_floor=1.5)


def test_make_law_passes_partial_support_to_every_law(tmp_path):
    f = _files(tmp_path)
    for name in ("bc", "fftf", "ffcm"):
        law = make_law(name, **_read_by(name, f), partial=True, partial_floor=0.5)
        assert law.partial and law.partial_floor == 0.5
