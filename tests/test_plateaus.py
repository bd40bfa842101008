"""Static plateau detection on raw calibration recordings."""

import numpy as np
import pytest

from armweight import IdentificationError
from armweight.identify import HOLD_COLUMNS, detect_holds, find_holds, local_velocity
from armweight.sim import synthetic_calibration


def _true_hold_mask(recording):
    return recording.pose >= 0


def test_velocity_of_a_sinusoid_matches_its_derivative():
    t = np.arange(0.0, 5.0, 0.001)
    q = 0.5 * np.sin(2 * np.pi * 0.5 * t)
    exact = 0.5 * 2 * np.pi * 0.5 * np.cos(2 * np.pi * 0.5 * t)
    # The least-squares slope of sin(ω(t0 + τ)) over the centred offsets τ_k = k·dt is
    # ω cos(ω t0) · Σ τ_k sin(ω τ_k) / (ω Σ τ_k²): an exact discrete attenuation factor.
    omega, tau = 2 * np.pi * 0.5, np.arange(-50, 51) * 0.001
    factor = np.sum(tau * np.sin(omega * tau)) / (omega * np.sum(tau**2))
    assert 0.99 < factor < 1.0
    np.testing.assert_allclose(
        local_velocity(t, q)[100:-100], factor * exact[100:-100], rtol=1e-9, atol=1e-9
    )


def test_detection_finds_every_pose_of_v_protocol_and_only_held_samples():
    rec = synthetic_calibration(pose_labels=True, seed=4)
    holds = find_holds(rec, use_labels=False)
    truth = np.array(rec.meta.extra["truth"]["poses_rad"])
    assert holds.method == "velocity"
    assert holds.n_holds == truth.size
    assert list(holds.table.columns) == list(HOLD_COLUMNS)
    np.testing.assert_allclose(holds.table["q_mean_rad"], truth, atol=1e-4)
    # No kept sample lies in a move; each hold keeps most of its 5 s minus the trims.
    assert not np.any(holds.mask & ~_true_hold_mask(rec))
    assert holds.table["duration_s"].between(4.2, 4.6).all()
    assert holds.span_rad == pytest.approx(np.deg2rad(39.53 + 85.94), abs=1e-3)


def test_labels_define_the_holds_when_present():
    rec = synthetic_calibration(pose_labels=True, seed=5)
    holds = find_holds(rec)
    assert holds.method == "labels"
    assert holds.table["label"].tolist() == list(range(20))
    # Trimming applies to labelled holds too: 5 s - 0.5 s - 0.2 s.
    np.testing.assert_allclose(holds.table["duration_s"], 4.3, atol=2e-3)
    kept = holds.mask
    np.testing.assert_array_equal(
        rec.pose[kept], holds.table["label"].to_numpy()[holds.sample_hold[kept]]
    )


def test_zero_trims_keep_the_whole_labelled_hold():
    rec = synthetic_calibration(pose_labels=True, seed=5, n_poses=6)
    holds = find_holds(rec, trim_start_s=0.0, trim_end_s=0.0)
    np.testing.assert_array_equal(holds.mask, rec.pose >= 0)


def test_detection_is_robust_to_encoder_noise_glitches_and_jitter():
    rec = synthetic_calibration(pose_labels=True, seed=6, encoder_noise_rad=1e-3)
    rng = np.random.default_rng(0)
    t = rec.t + rng.uniform(-2e-4, 2e-4, rec.t.size)  # an OS-paced 1 kHz loop
    q = rec.q.copy()
    q[2500] += 0.02  # a one-sample encoder glitch inside the first hold
    holds = detect_holds(t, q, rec.F)
    assert holds.n_holds == 20
    assert not np.any(holds.mask & ~_true_hold_mask(rec))


def test_holds_shorter_than_the_minimum_are_not_holds():
    rec = synthetic_calibration(hold_s=0.8, n_poses=6, seed=1, pose_labels=True)
    assert find_holds(rec, use_labels=False).n_holds == 0
    assert find_holds(rec, use_labels=False, min_hold_s=0.5, trim_start_s=0.1).n_holds == 6


def test_force_statistics_per_hold():
    rec = synthetic_calibration(pose_labels=True, seed=8, force_noise_N=0.25, settle_s=0.0)
    holds = find_holds(rec)
    for row in holds.table.itertuples():
        index = holds.sample_hold == row.hold
        assert row.F_mean_N == pytest.approx(rec.F[index].mean())
        assert row.n_samples == index.sum()
    assert holds.table["F_std_N"].between(0.2, 0.3).all()


def test_adjacent_labels_without_a_move_are_separate_holds():
    t = np.arange(0.0, 4.0, 0.001)
    q = np.where(t < 2.0, -0.5, 0.5)
    pose = np.where(t < 2.0, 0, 1)
    holds = detect_holds(t, q, np.ones_like(t), pose=pose, trim_start_s=0.1, trim_end_s=0.1)
    assert holds.table["label"].tolist() == [0, 1]
    np.testing.assert_allclose(holds.table["q_mean_rad"], [-0.5, 0.5])


@pytest.mark.parametrize(
    "settings",
    [{"velocity_threshold": 0.0}, {"min_hold_s": -1.0}, {"trim_start_s": -0.1}],
)
def test_impossible_settings_are_refused(settings):
    rec = synthetic_calibration(n_poses=4, seed=0)
    with pytest.raises(IdentificationError, match="settings"):
        find_holds(rec, **settings)


@pytest.mark.slow
def test_velocity_keeps_its_precision_over_hours():
    t = np.arange(0.0, 3 * 3600.0, 0.001)
    q = 0.3 + 0.1 * np.sin(0.5 * t)
    error = local_velocity(t, q) - 0.05 * np.cos(0.5 * t)
    assert np.abs(error[100:-100]).max() < 1e-4


@pytest.mark.parametrize("start", [205, 334, 1025])
def test_a_sample_exactly_a_trim_from_the_hold_s_ends_is_kept_whatever_its_rounding(start):
    # Sample times are k·dt in floating point: t[k + 500] >= t[k] + 0.5 is False for k = 205
    # and 334 (and t[k - 200] <= t[k] - 0.2 for k = 1025) by rounding alone. Counted in whole
    # samples, a 3 s hold trimmed by 0.5 s and 0.2 s keeps samples start+500 .. stop-1-200.
    dt = 1e-3
    t = np.arange(start + 4000) * dt
    pose = np.full(t.size, -1)
    stop = start + 3000
    pose[start:stop] = 0
    holds = detect_holds(t, np.zeros_like(t), np.ones_like(t), pose=pose)
    (row,) = holds.table.itertuples(index=False)
    assert row.n_samples == (stop - 1 - 200) - (start + 500) + 1
    assert np.flatnonzero(holds.sample_hold == 0)[[0, -1]].tolist() == [start + 500, stop - 201]
