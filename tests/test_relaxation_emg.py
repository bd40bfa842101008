"""The relaxation check end to end (issue 27): a participant who does not relax at one hold.

``armweight device serve --tense-at S --tense-for D`` is V's ABLE-like elbow whose participant
holds up their own arm for D seconds from S after the first enabled command; its EMG goes out
over LSL. ``armweight session run v-calibration --emg SOURCE`` records that stream, judges the
user relaxed or not from V's causal envelope against the approach's resting level (Hodges &
Bui's mean + 3 SD), and its host extends, then repeats, the hold the tension falls in. Both run
as real processes on loopback, as in a lab: the device, the host, the LSL stream between them.
"""

import re
import signal
import subprocess
import sys
from contextlib import contextmanager

import numpy as np
import pytest

from armweight.io.recording import read_recording

PARTICIPANT = 5
#: Normal priority and a watchdog that a stall of this shared machine does not fire.
_TOLERANT = ("--priority", "0", "--watchdog-periods", "250")


@contextmanager
def tense_device(tense_at_s, tense_for_s):
    """The device: yields (port, lever arm l [m], the EMG stream's source_id)."""
    command = [sys.executable, "-m", "armweight.cli", "device", "serve", "--participant",
               str(PARTICIPANT), "--port", "0", "--tense-at", str(tense_at_s), "--tense-for",
               str(tense_for_s)]  # fmt: skip
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first, second = process.stdout.readline(), process.stdout.readline()
        port = re.search(r"udp://127\.0\.0\.1:(\d+)", first)
        lever = re.search(r"l = ([0-9.]+) m", first)
        source = re.search(r"source_id (\S+),", second)
        assert port and lever and source, first + second + process.stderr.read()
        yield int(port.group(1)), float(lever.group(1)), source.group(1)
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
        process.communicate(timeout=20)


def _calibrate(tmp_path, *, tense_at_s, tense_for_s, sets=()):
    """A checked v-calibration with the tense participant; the recording and the host's output."""
    out = tmp_path / "calib_P05.parquet"
    with tense_device(tense_at_s, tense_for_s) as (port, lever, source):
        done = subprocess.run(
            [sys.executable, "-m", "armweight.cli", "session", "run", "v-calibration",
             "--device", f"udp://127.0.0.1:{port}", "--subject", "P05", "--l-m", str(lever),
             "--emg", source, *_TOLERANT, *[a for s in sets for a in ("--set", s)],
             "--out", str(out)],
            capture_output=True, text=True, timeout=900,
        )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    return read_recording(out), done.stdout


def _holds(recording):
    entry = recording.meta.extra["relaxation"]
    assert entry["checked"] is True, entry
    return entry["holds"]


def _identify(path, tmp_path):
    params = tmp_path / "p.json"
    done = subprocess.run([sys.executable, "-m", "armweight.cli", "identify", str(path),
                           "--out", str(params)], capture_output=True, text=True)  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    import json

    return json.loads(params.read_text()), done.stdout


def test_a_hold_the_participant_does_not_relax_in_is_repeated_and_identify_uses_its_retry(
    tmp_path,
):
    # Four holds of 2 s, 1 s moves, a 3 s approach (the resting level: its [0.5, 3] s): hold 2
    # runs from about 6 s. The participant tenses at 6.3 s for 2.5 s; an attempt may run 1 s
    # past its 2 s of relaxed samples, so the first attempt at hold 2 fails and the second,
    # after the tension, counts.
    sets = ("poses=4", "hold_s=2", "move_s=1", "relax_extend_s=1")
    recording, _ = _calibrate(tmp_path, tense_at_s=6.3, tense_for_s=2.5, sets=sets)
    holds = _holds(recording)
    assert [h["pose"] for h in holds] == [0, 1, 2, 3]  # the pose labels count from 0
    data = recording.data
    for h in holds:
        rows = data[(data["t"] >= h["attempts"][0]["t_start_s"])
                    & (data["t"] <= h["attempts"][-1]["t_end_s"])]  # fmt: skip
        gate = rows["relaxed"].value_counts().to_dict()
        print(f"\npose {h['pose']}: {len(h['attempts'])} attempt(s), extended "
              f"{h['extended_s']:.3f} s; gate periods relaxed/not/unknown {gate.get(1, 0)}/"
              f"{gate.get(0, 0)}/{gate.get(-1, 0)}")  # fmt: skip
    assert [h["verdict"] for h in holds] == ["relaxed"] * 4, holds
    # Hold 2's first attempt fell in the tension and failed; a later one, after it, counted.
    # (The other holds count at once on an idle machine; under load a stalled EMG stream reads
    # as unknown for a moment, which may cost one of them an attempt too: not asserted.)
    second = holds[1]
    assert len(second["attempts"]) >= 2 and second["attempts"][0]["outcome"] != "relaxed"
    assert second["accepted"]["attempt"] >= 2
    first_try = data[(data["t"] >= second["attempts"][0]["t_start_s"])
                     & (data["t"] <= second["attempts"][0]["t_end_s"])]  # fmt: skip
    # The first attempt failed on the EMG's verdict, not on a stalled stream.
    assert (first_try["relaxed"] == 0).sum() > 0.5 * len(first_try)
    # The accepted window lies after the tension (on the recording's clock, the device counts
    # from its first enabled command, a ramp-in's fraction of a second after t = 0).
    window = data[(data["t"] >= second["accepted"]["t_start_s"])
                  & (data["t"] <= second["accepted"]["t_end_s"])]  # fmt: skip
    assert np.all(window["relaxed"] == 1)
    assert second["accepted"]["t_start_s"] > 6.3 + 2.5 - 0.5
    # The EMG companion's file is beside the recording, on its clock.
    emg = read_recording(recording.source.with_name("calib_P05_emg.parquet"), required=("t",))
    assert {"emg_biceps", "emg_triceps_long"} <= set(emg.data.columns)
    assert emg.data["t"].iloc[0] < 0.5 and emg.data["t"].iloc[-1] > data["t"].iloc[-1] - 1.0
    # identify fits the four accepted windows only.
    params, said = _identify(recording.source, tmp_path)
    assert "4 holds" in said or "4 of 4" in said, said
    assert 0.5 < params["m_eq_kg"] < 5.0


@pytest.mark.slow
def test_v_calibration_with_a_tense_hold_identifies_as_the_all_relaxed_one(tmp_path):
    # V's calibration (20 holds of 5 s): the participant tenses through most of hold 5 (from
    # about 31 s: approach 3 s + 4 × 7 s) for 6 s, more than its 5 s extension: hold 5 is
    # repeated. The identification of what the host kept lies within the confidence intervals
    # of the offline all-relaxed calibration of the same participant.
    from armweight.identify.sagittal import identify_sagittal
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import simulate_calibration

    recording, _ = _calibrate(tmp_path, tense_at_s=31.5, tense_for_s=6.0)
    holds = _holds(recording)
    assert [h["verdict"] for h in holds] == ["relaxed"] * 20, holds
    repeated = [h["pose"] for h in holds if len(h["attempts"]) > 1]
    assert repeated == [4], holds  # the fifth hold (pose labels count from 0)

    def jm(rec):
        summary = identify_sagittal(rec).summary()
        return summary[summary["model"] == "jm"].iloc[0]

    wire = jm(recording)
    offline = jm(simulate_calibration(sample_participant(PARTICIPANT), seed=0))
    print(
        f"\ntense hold repeated: m_eq {wire['m_eq_kg']:.4f} kg, φ_h {wire['phi_rad']:.4f} rad; "
        f"offline all relaxed: m_eq {offline['m_eq_kg']:.4f} [{offline['m_eq_lo']:.4f}, "
        f"{offline['m_eq_hi']:.4f}], φ_h {offline['phi_rad']:.4f} [{offline['phi_lo']:.4f}, "
        f"{offline['phi_hi']:.4f}]; hold 5 extended {holds[4]['extended_s']:.3f} s"
    )
    assert offline["m_eq_lo"] <= wire["m_eq_kg"] <= offline["m_eq_hi"], (wire, offline)
    assert offline["phi_lo"] <= wire["phi_rad"] <= offline["phi_hi"], (wire, offline)
