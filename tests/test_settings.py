"""One settings schema across C++, C and Python (issue 25, item 6).

The Python dataclasses :class:`~armweight.control.LawSettings` and
:class:`~armweight.control.ArmLawSettings` must have the fields and defaults of the native
structs (read from default-constructed bound structs, so that a change of a C++ default fails
here); every struct crosses the binding by field name; the core's ``validate`` refuses each bad
field with one line naming it; and the run-time controls (``set_alpha``, ``set_settings``,
``reset_bumpless``) behave as ``law.hpp`` and ``arm.hpp`` say.
"""

import dataclasses
import math

import numpy as np
import pytest

from armweight import ArmweightError, _core
from armweight.control import (
    ArmLawSettings,
    Feedforward,
    ForceLaw,
    LawSettings,
    RobotCompensation,
    SupportModel,
    make_arm_law,
    make_law,
)
from armweight.control.arm import ARM_GAIN_NAMES
from armweight.control.factory import GAIN_NAMES

ROBOT = RobotCompensation(inertia_kgm2=0.04, gravity_cos_Nm=2.0, gravity_sin_Nm=-0.17,
                          coulomb_Nm=0.05, viscous_Nms_rad=0.04)  # fmt: skip
SUPPORT = SupportModel(m_eq_kg=1.93, phi_poly_rad=(0.21, 0.05), lever_m=0.18)
FF = Feedforward(fftf_slope=0.2, fftf_intercept_N=0.4, ffcm_slope_N_rad=-1.7, ffcm_intercept_N=0.8)
DT = 1e-3
ARM = {"kind": "arm_weight", "method": "equilibrium",
       "support_N": {"upper_arm": 10.0, "forearm": 8.0}}  # fmt: skip
SETTINGS = [(LawSettings, _core.LawSettings), (ArmLawSettings, _core.ArmLawSettings)]
IDS = ["LawSettings", "ArmLawSettings"]


def _bound_fields(native_type) -> set:
    """The attributes of a bound struct: its properties (one def_rw per C++ field)."""
    return {name for name, value in vars(native_type).items() if isinstance(value, property)}


def _plain(value):
    """A bound field's value in Python's spelling (the Fallback enum as its name)."""
    return value.name if isinstance(value, _core.Fallback) else value


@pytest.mark.parametrize(("python", "native"), SETTINGS, ids=IDS)
def test_the_dataclass_has_the_native_structs_fields_and_defaults(python, native):
    bound = native()  # the C++ defaults
    names = {f.name for f in dataclasses.fields(python)}
    assert names == _bound_fields(native) == set(native._fields)
    defaults = python()
    for name in names:
        expected = _plain(getattr(bound, name))
        assert getattr(defaults, name) == expected, name
        assert type(getattr(defaults, name)) is type(expected), name


@pytest.mark.parametrize(("python", "native"), SETTINGS, ids=IDS)
def test_settings_round_trip_by_name(python, native):
    changed = {}
    for k, f in enumerate(dataclasses.fields(python)):
        if f.name == "fallback":
            changed[f.name] = "transparent"
        elif isinstance(f.default, bool):
            changed[f.name] = not f.default
        elif isinstance(f.default, int):
            changed[f.name] = f.default + k + 1
        else:
            changed[f.name] = f.default + 0.125 * (k + 1)  # distinct, exact in binary
    settings = python(**changed)
    assert len(set(map(repr, changed.values()))) == len(changed)
    out = settings.native()
    assert isinstance(out, native)
    for name, value in changed.items():
        assert _plain(getattr(out, name)) == value, name
    assert python.from_native(out) == settings
    assert repr(out).startswith(f"{native.__name__}(") and "kp=" in repr(out)


def test_a_law_keeps_the_settings_it_was_given():
    settings = LawSettings(
        alpha=0.7, lever_m=0.21, kp=0.25, ki=0.004, torque_limit=15.0, rate_limit=1500.0,
        force_range=120.0, max_speed=18.0, stuck_samples=200, hold_samples=40,
        fallback="transparent", partial=True, partial_speed_rad_s=0.35, partial_floor=0.3,
        partial_time_s=0.07, period_s=2e-3, period_ratio=3.0, q_min_rad=-1.4, q_max_rad=1.3,
    )  # fmt: skip
    assert all(getattr(settings, f.name) != f.default for f in dataclasses.fields(LawSettings))
    law = ForceLaw(ROBOT, SUPPORT, FF, settings=settings)
    assert law.settings == settings and law.kp == 0.25 and law.q_max_rad == 1.3
    assert law.lever_m == 0.21 and law.alpha == 0.7
    # The same through make_law's keywords, by name.
    options = {k: v for k, v in dataclasses.asdict(settings).items() if k != "alpha"}
    assert set(options) == set(GAIN_NAMES)
    assert ForceLaw(ROBOT, SUPPORT, FF, alpha=0.7, **options).settings == settings


def test_the_gain_names_are_the_settings_fields():
    assert set(GAIN_NAMES) == {f.name for f in dataclasses.fields(LawSettings)} - {"alpha"}
    assert set(ARM_GAIN_NAMES) == {f.name for f in dataclasses.fields(ArmLawSettings)} - {
        "alpha", "feedback"}  # fmt: skip
    assert {"period_s", "period_ratio", "q_min_rad", "q_max_rad"} <= set(GAIN_NAMES)
    assert {"period_s", "period_ratio", "range_margin_rad"} <= set(ARM_GAIN_NAMES)


def test_the_parameter_structs_cross_the_binding_by_name():
    for value, native in ((ROBOT, _core.RobotCompensation), (SUPPORT, _core.SupportModel),
                          (FF, _core.Feedforward)):  # fmt: skip
        out = value.native()
        assert isinstance(out, native)
        assert {f.name for f in dataclasses.fields(value)} <= set(native._fields)
        for f in dataclasses.fields(value):
            got = getattr(out, f.name)
            assert (tuple(got) if f.name == "phi_poly_rad" else got) == getattr(value, f.name)
    assert SUPPORT.native().phi_terms == 2
    assert _core.support_force(SUPPORT.native(), 0.3) == SUPPORT.force(0.3)
    assert _core.robot_torque(ROBOT.native(), 0.3, 0.1) == ROBOT.torque(0.3, 0.1)
    with pytest.raises(ArmweightError, match="1 to 8 coefficients"):
        SupportModel(m_eq_kg=1.0, phi_poly_rad=()).native()


BAD = [
    ("torque_limit", math.nan), ("torque_limit", math.inf), ("torque_limit", 0.0),
    ("torque_limit", -1.0), ("rate_limit", math.nan), ("rate_limit", 0.0),
    ("max_speed", math.inf), ("max_speed", -2.0), ("kp", math.nan), ("kp", -0.1),
    ("ki", math.inf), ("force_range", 0.0), ("period_s", 0.0), ("period_s", math.nan),
    ("period_s", 2.0), ("period_ratio", 0.5), ("period_ratio", math.inf),
    ("q_min_rad", math.nan), ("q_min_rad", -4.0), ("q_max_rad", math.inf), ("q_max_rad", 4.0),
    ("q_max_rad", -1.6), ("alpha", 1.5), ("alpha", math.nan), ("lever_m", math.inf),
    ("lever_m", 2.5), ("stuck_samples", -1), ("hold_samples", -1),
]  # fmt: skip


@pytest.mark.parametrize(("field", "value"), BAD, ids=[f"{f}={v}" for f, v in BAD])
def test_a_bad_field_is_one_line_naming_it(field, value):
    settings = LawSettings(**{field: value})
    message = f"settings.{field} = "
    with pytest.raises(ArmweightError) as caught:
        settings.validate()
    assert str(caught.value).startswith(message) and "\n" not in str(caught.value)
    with pytest.raises(ArmweightError, match=f"^{message}"):
        ForceLaw(ROBOT, SUPPORT, FF, settings=settings)
    with pytest.raises(ArmweightError, match=f"^{message}"):
        ForceLaw(ROBOT, SUPPORT, FF, **{field: value})
    # set_settings refuses it too, and leaves the law as it was.
    law = ForceLaw(ROBOT, SUPPORT, FF)
    with pytest.raises(ArmweightError, match=f"^{message}"):
        law.set_settings(settings)
    assert law.settings == LawSettings()


@pytest.mark.parametrize(
    ("field", "value", "needle"),
    [
        ("fallback", "none", "settings.fallback = 'none': must be 'zero' or 'transparent'"),
        ("stuck_samples", 2.5, "settings.stuck_samples = 2.5: must be a whole number"),
        ("hold_samples", math.nan, "settings.hold_samples = nan: must be a whole number"),
        ("kp", "0.3", "settings.kp = '0.3': must be a number"),
        ("partial", "yes", "settings.partial = 'yes': must be True or False"),
    ],
)
def test_a_field_of_the_wrong_type_is_one_line_naming_it(field, value, needle):
    with pytest.raises(ArmweightError) as caught:
        LawSettings(**{field: value}).native()
    assert str(caught.value) == needle


def test_the_partial_settings_are_checked_with_partial_support_on():
    with pytest.raises(ArmweightError, match=r"^settings\.partial_floor = 1\.5: must be"):
        ForceLaw(ROBOT, SUPPORT, FF, partial=True, partial_floor=1.5)
    ForceLaw(ROBOT, SUPPORT, FF, partial_floor=1.5)


@pytest.mark.parametrize(
    ("field", "value"),
    [("torque_limit", math.nan), ("period_s", 0.0), ("period_ratio", 0.9), ("kp", -1.0),
     ("range_margin_rad", -0.01), ("max_speed", math.inf), ("rate_limit", 0.0)],
)  # fmt: skip
def test_the_arm_law_refuses_a_bad_field_in_one_line(field, value):
    with pytest.raises(ArmweightError) as caught:
        make_arm_law("bc", arm=ARM, **{field: value})
    assert str(caught.value).startswith(f"arm settings.{field} = ")
    assert "\n" not in str(caught.value)
    with pytest.raises(ArmweightError, match=f"^arm settings.{field} = "):
        ArmLawSettings(**{field: value}).validate()


def test_make_law_refuses_an_unknown_option():
    with pytest.raises(ArmweightError, match=r"unknown option\(s\) \['period'\]"):
        make_law("transparent", robot=ROBOT_FILE, period=1e-3)


ROBOT_FILE = {"kind": "robot_dynamics", **ROBOT.to_dict()}


def _inputs(k):
    """q [rad], dq [rad/s], F [N] of period k: a slow, in-range movement, a live reading."""
    return 0.2 + 0.1 * math.sin(2e-3 * k), 0.2 * math.cos(2e-3 * k), 5.0 + 0.01 * (k % 7)


def _moving(law, start, stop):
    """Step a 1-DoF law through periods start..stop-1 of _inputs; the torques."""
    tau = []
    for k in range(start, stop):
        q, dq, F = _inputs(k)
        tau.append(law.step(q=q, dq=dq, F=F, dt=DT))
    return np.array(tau)


def test_set_alpha_ramps_linearly_over_normal_periods():
    law = ForceLaw(ROBOT, SUPPORT, FF)
    _moving(law, 0, 10)
    law.set_alpha(0.5, ramp_s=0.02)  # 20 periods of 1 ms
    assert law.alpha == 1.0 and law.settings.alpha == 0.5
    for k in range(1, 31):
        _moving(law, 9 + k, 10 + k)
        assert law.mode == "normal"
        assert law.alpha == pytest.approx(max(0.5, 1.0 - 0.5 * k / 20), abs=1e-12), k
    assert law.target_force(0.3) == pytest.approx(0.5 * SUPPORT.force(0.3), rel=1e-12)
    law.set_alpha(0.8)  # no ramp: at once
    assert law.alpha == 0.8
    for bad in ({"alpha": 1.2}, {"alpha": 0.5, "ramp_s": -1.0}, {"alpha": 0.5, "ramp_s": math.nan}):
        with pytest.raises(ArmweightError, match=r"^set_alpha\.(alpha|ramp_s) = "):
            law.set_alpha(**bad)


def test_set_settings_keeps_the_state():
    law = ForceLaw(ROBOT, SUPPORT, FF)
    _moving(law, 0, 300)
    integral, torque, mode = law.integral, law.last_torque, law.mode
    assert integral != 0.0 and mode == "normal"
    law.set_settings(law.settings.replace(kp=0.2, torque_limit=15.0))
    assert (law.integral, law.last_torque, law.mode) == (integral, torque, mode)
    assert law.kp == 0.2 and law.torque_limit == 15.0
    # The next period goes on from there: the integral grows by e dt.
    _moving(law, 300, 301)
    error = law.last_target - _inputs(300)[2]
    assert law.integral == pytest.approx(integral + error * DT, rel=1e-12)
    with pytest.raises(ArmweightError, match="takes a LawSettings"):
        law.set_settings({"kp": 0.2})


def test_reset_bumpless_starts_from_the_current_torque():
    rate = 100.0  # N·m/s: 0.1 N·m per period
    law = ForceLaw(ROBOT, SUPPORT, FF, rate_limit=rate)
    torque = _moving(law, 0, 500)[-1]
    assert abs(torque) > 10 * rate * DT and law.mode == "normal"
    law.reset_bumpless()
    assert law.integral == 0.0 and law.mode == "normal"
    first = _moving(law, 500, 501)[0]
    assert abs(first - torque) <= rate * DT + 1e-12  # from the torque commanded last
    law.reset()
    first = _moving(law, 501, 502)[0]
    assert abs(first) <= rate * DT + 1e-12  # from zero


def test_the_arm_laws_torque_limits_are_the_lower_of_the_cap_and_the_urdfs_effort():
    # src/armweight/data/armin5.urdf: effort 60, 60, 40, 30, 10 N·m; ranges ±1.6 rad but the
    # elbow's [0, 2.4] rad.
    effort = np.array([60.0, 60.0, 40.0, 30.0, 10.0])
    law = make_arm_law("bc", arm=ARM)
    limits = law.joint_limits
    assert list(limits.columns) == ["torque_limit_Nm", "q_min_rad", "q_max_rad"]
    assert limits.index.name == "joint" and list(limits.index) == law.robot.joint_names
    np.testing.assert_array_equal(limits["torque_limit_Nm"], np.minimum(30.0, effort))
    np.testing.assert_allclose(limits["q_min_rad"], [-1.65, -1.65, -1.65, -0.05, -1.65],
                               rtol=0, atol=1e-15)  # fmt: skip
    np.testing.assert_allclose(limits["q_max_rad"], [1.65, 1.65, 1.65, 2.45, 1.65],
                               rtol=0, atol=1e-15)  # fmt: skip
    wider = make_arm_law("bc", arm=ARM, torque_limit=50.0, range_margin_rad=0.0)
    np.testing.assert_array_equal(wider.joint_limits["torque_limit_Nm"], np.minimum(50.0, effort))
    assert wider.joint_limits["q_max_rad"].iloc[3] == 2.4


def test_the_arm_law_takes_joint_limits_and_settings_at_run_time():
    law = make_arm_law("bc", arm=ARM)
    law.set_joint_limits(torque_limit=[5.0] * 5)
    np.testing.assert_array_equal(law.joint_limits["torque_limit_Nm"], 5.0)
    assert law.joint_limits["q_max_rad"].iloc[3] == pytest.approx(2.45)  # kept
    with pytest.raises(ArmweightError, match="torque_limit needs 5 values"):
        law.set_joint_limits(torque_limit=[5.0] * 4)
    with pytest.raises(ArmweightError, match=r"^joint limits\.torque_limit = 0: must be"):
        law.set_joint_limits(torque_limit=[0.0] * 5)
    # New settings recompute the limits from the URDF.
    law.set_settings(law.settings.replace(torque_limit=20.0, kp=1.0))
    np.testing.assert_array_equal(law.joint_limits["torque_limit_Nm"], [20, 20, 20, 20, 10])
    assert law.kp == 1.0 and law.settings.feedback
    with pytest.raises(ArmweightError, match="feedback cannot change"):
        law.set_settings(law.settings.replace(feedback=False))
    law.set_alpha(0.5, ramp_s=0.01)
    zero = {"upper_arm": [0.0] * 6, "forearm": [0.0] * 6}
    q = [0.0, 0.0, 0.0, 0.5, 0.0]
    for k in range(1, 6):
        law.step(q=q, dq=[0.0] * 5, wrenches=zero, dt=DT)
        assert law.alpha == pytest.approx(1.0 - 0.5 * k / 10, abs=1e-12)
    law.reset_bumpless()
    assert law.mode == "normal" and len(law.last_torque) == 5
