"""`armweight emg`: V's envelope and J's SRE of a recording, against scipy alone
(tests/emg_reference.py). The same check on a real recording is in tests/test_lab_real.py."""

import json

import numpy as np
import pandas as pd
import pytest
from emg_reference import j_sre, v_envelope

from armweight.cli import main


def _bursts(n=9000, fs=2000.0):
    rng = np.random.default_rng(21)
    t = np.arange(n) / fs
    gain = np.c_[1 + 4 * (np.sin(2 * np.pi * 0.5 * t) > 0.6), 0.5 + (t > 2.0)]
    return t, 1e-4 * rng.standard_normal((n, 2)) * gain + 3e-3  # an offset the band-pass removes


def test_emg_equals_an_independent_scipy_implementation(tmp_path, capsys):
    t, x = _bursts()
    path = tmp_path / "emg.csv"
    pd.DataFrame({"t": t, "emg_biceps": x[:, 0], "emg_triceps_long": x[:, 1]}).to_csv(
        path, index=False
    )
    out = tmp_path / "env.parquet"
    assert main(["emg", str(path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    got = pd.read_parquet(out)
    expected, peak = v_envelope(x, 2000.0)
    sre, sre_mean = j_sre(x, 2000.0)
    np.testing.assert_allclose(
        got[["v_env_biceps", "v_env_triceps_long"]], expected, rtol=1e-10, atol=1e-12
    )
    np.testing.assert_allclose(got[["sre_biceps", "sre_triceps_long"]], sre, rtol=1e-10, atol=1e-16)
    np.testing.assert_array_equal(got["t"], t)
    side = json.loads(out.with_suffix(".json").read_text())
    summary = pd.DataFrame(side["summary"])
    np.testing.assert_allclose(summary["max_rectified_V"], peak, rtol=1e-12)
    np.testing.assert_allclose(summary["sre_mean_V"], sre_mean, rtol=1e-10)
    assert list(summary["n_sre_samples"]) == [9000 - 2 * 1500] * 2
    assert side["kind"] == "emg_envelopes"
    assert side["sample_rate_hz"] == pytest.approx(2000.0, rel=1e-12)  # 1 / median step of t
    assert "triceps_long" in printed and "wrote" in printed
