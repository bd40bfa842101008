"""The session host against the virtual device, for real: a device process on loopback.

Every test starts ``armweight device serve`` as a subprocess on a free UDP port and drives it
from this process through the native host (its own real-time thread), as a lab's host PC
drives its robot. The faults of issue 26: lost datagrams (1 % and 10 %), delay spikes, a device
that stops answering, an emergency stop, malformed datagrams, a device restarted mid-session,
and the host killed with SIGKILL. The machine is a shared 2-core box: the tests assert on
states, counts and bounds, never on tight timings.
"""

import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from armweight.io.protocol import Protocol
from armweight.io.recording import RecordingMeta, read_recording
from armweight.session.companion import Companion
from armweight.session.host import run_session, sagittal_device
from armweight.session.schedule import CUES, Segment
from armweight.sim.able import AbleRobot
from armweight.sim.protocols import PositionLaw, nominal_compensation

PARTICIPANT = 3
# session run's options in the tests but the watchdog's own: normal priority, and K = 250 so that
# a stall of this shared machine (the device is an ordinary process) does not end the session.
_TOLERANT = ("--priority", 0, "--watchdog-periods", 250)


@contextmanager
def virtual_device(*options, port=0):
    """``armweight device serve`` in another process: yields (port, process, counters dict)."""
    command = [sys.executable, "-m", "armweight.cli", "device", "serve", "--participant",
               str(PARTICIPANT), "--port", str(port), *map(str, options)]  # fmt: skip
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)  # fmt: skip
    counters = {}
    try:
        line = process.stdout.readline()
        found = re.search(r"udp://127\.0\.0\.1:(\d+)", line)
        assert found, line + process.stderr.read()
        yield int(found.group(1)), process, counters
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
        out, _err = process.communicate(timeout=20)
        stopped = [line for line in out.splitlines() if line.startswith("stopped:")]
        if stopped:
            counters.update(
                {k: float(v) for k, v in (pair.split("=") for pair in stopped[0].split()[1:])}
            )


def _hold(duration_s=1.5, *, approach_s=0.5, q=0.0):
    """A short position-mode protocol: approach q from where the device is, then hold it."""
    return [
        Segment("position", approach_s, reference="move", q_to=(q,), cue=CUES["relax"],
                phase="approach"),
        Segment("position", duration_s, reference="hold", q_to=(q,), cue=CUES["relax"],
                pose=0, phase="hold"),
    ]  # fmt: skip


def _session(port, tmp_path, segments, name="rec.parquet", **options):
    # Only the watchdog's own test keeps K = 20: elsewhere a stall of this shared machine (the
    # device is an ordinary process) must not end the session the test is about.
    options.setdefault("watchdog_periods", 250)
    robot = AbleRobot()
    position = PositionLaw(nominal_compensation(robot))
    return run_session(
        segments, device=sagittal_device(), uri=f"udp://127.0.0.1:{port}",
        out=tmp_path / name, controllers={"position": position},
        protocol=Protocol("calibration"), protocol_name="test-hold",
        meta=RecordingMeta(l_m=0.16), priority=0, **options,
    )  # fmt: skip


def test_a_clean_session_completes_and_records_every_period(tmp_path):
    with virtual_device() as (port, _, device):
        result = _session(port, tmp_path, _hold(1.5))
    assert result.reason == "completed", result
    recording = read_recording(result.path)
    data = recording.data
    # 2 s of protocol at 1 kHz, then the 0.5 s ramp-out: one row per period.
    assert 2500 <= len(data) <= 2510
    assert result.counters["periods"] == len(data)
    assert result.counters["ring_overflows"] == 0
    # Loopback loses nothing, and nothing malformed arrives.
    assert result.counters["lost"] == 0
    assert result.counters["dropped_corrupt"] == result.counters["dropped_version"] == 0
    # The device's clock paces the loop: the median period is its 1 ms.
    assert 0.9e-3 <= result.timing["period"]["p50_s"] <= 1.1e-3
    # The position mode held the device at q = 0 (the hold's second half).
    hold = data[(data["pose"] == 0) & (data["t"] > 1.25)]
    assert np.abs(hold["q"]).max() < 0.02
    assert recording.meta.extra["session_result"]["reason"] == "completed"
    assert device["commands"] > 2400


class _Counting(Companion):
    """Counts the rows it is given and checks they come in order."""

    name = "counting"

    def start(self, session):
        self.session, self.rows_seen, self.polls, self.last_t = session, 0, 0, -math.inf
        assert session.host.start_monotonic_s is None  # the loop has not started yet

    def rows(self, rows):
        t = self.session.column(rows, "t")
        assert t[0] > self.last_t and np.all(np.diff(t) > 0)
        self.last_t = t[-1]
        self.rows_seen += len(rows)
        # host_time is CLOCK_MONOTONIC since the loop's start: a row was recorded before now.
        start = self.session.host.start_monotonic_s
        behind = time.monotonic() - start - self.session.column(rows, "host_time")[-1]
        assert 0.0 <= behind < 10.0

    def poll(self):
        self.polls += 1

    def stop(self, reason):
        return {"rows": self.rows_seen, "polls": self.polls, "reason": reason}


class _Failing(Companion):
    name = "failing"

    def __init__(self):
        self.stopped = False

    def rows(self, rows):
        raise RuntimeError("a live view that died")

    def stop(self, reason):
        self.stopped = True


def test_companions_see_every_row_and_one_that_fails_does_not_end_the_session(tmp_path):
    counting, failing = _Counting(), _Failing()
    with virtual_device() as (port, _, _device):
        result = _session(port, tmp_path, _hold(1.0), companions=[counting, failing])
    assert result.reason == "completed"
    entries = read_recording(result.path).meta.extra["companions"]
    # Every recorded row went to the companion, in order, and its end reached the sidecar.
    assert entries["counting"]["rows"] == result.periods == counting.rows_seen
    assert entries["counting"]["reason"] == "completed"
    # 1.5 s of protocol and a 0.5 s ramp-out, drained every 50 ms: tens of polls.
    assert entries["counting"]["polls"] >= 10
    # The failing one was cut off at its first batch, reported, and still closed.
    assert entries["failing"] == {"failed": "RuntimeError: a live view that died"}
    assert failing.stopped


@pytest.mark.parametrize("loss", [0.01, 0.10])
def test_lost_datagrams_are_counted_and_the_session_goes_on(tmp_path, loss):
    with virtual_device("--loss", loss, "--seed", 5) as (port, _, device):
        result = _session(port, tmp_path, _hold(2.0))
    assert result.reason == "completed"
    periods = result.counters["periods"]
    print(
        f"\nloss {loss:.0%}: {result.counters['lost']} of {periods} states lost, "
        f"{device['commands_lost']:.0f} of {device['commands']:.0f} commands, longest gap "
        f"{result.counters['longest_gap']} periods"
    )
    # The host counts every state lost by its sequence gap: about `loss` of them (a binomial
    # count, within 5 standard deviations).
    lost = result.counters["lost"]
    sd = math.sqrt(periods * loss * (1 - loss))
    assert abs(lost - loss * periods) < 5 * sd + 3
    assert (
        abs(device["commands_lost"] - loss * device["commands"])
        < 5 * math.sqrt(device["commands"] * loss) + 3
    )
    # A lost state is a period without one: the last torque is held, never a stale reaction.
    assert result.counters["missed"] >= lost * 0.5
    assert result.counters["longest_gap"] < 20


def test_delay_spikes_are_held_through_below_the_watchdog(tmp_path):
    with virtual_device("--spike-ms", 5, "--spike-every", 0.5) as (port, _, _device):
        result = _session(port, tmp_path, _hold(2.0))
    assert result.reason == "completed"
    print(
        f"\n5 ms spikes: longest gap {result.counters['longest_gap']} periods, "
        f"{result.counters['missed']} periods without a state"
    )
    # A 5 ms stall is 4-6 periods without a state, held through (K = 20).
    assert 3 <= result.counters["longest_gap"] < 20
    data = read_recording(result.path).data
    assert np.isfinite(data["tau_cmd"]).all()


def test_a_device_that_stops_answering_fires_the_watchdog(tmp_path):
    with virtual_device("--silent-after", 1.2) as (port, _, _device):
        result = _session(port, tmp_path, _hold(5.0), watchdog_periods=20)
    assert result.reason == "watchdog"
    data = read_recording(result.path).data
    fresh = np.flatnonzero(data["fresh"].to_numpy() == 1)
    after = data.iloc[fresh[-1] + 1 :]
    print(
        f"\nsilent device: watchdog after {len(after)} periods without a state "
        f"(K = 20, then the 0.5 s ramp-out)"
    )
    # K = 20 periods holding the last torque, then the ramp to zero over 0.5 s.
    assert 20 <= len(after) <= 20 + 510
    tau = np.abs(after["tau_cmd"].to_numpy())
    assert np.all(np.diff(tau[19:]) <= 1e-12) and tau[-1] < 1e-9


def test_the_emergency_stop_ends_the_session_at_once(tmp_path):
    with virtual_device("--estop-at", 1.0) as (port, _, _device):
        result = _session(port, tmp_path, _hold(5.0))
    assert result.reason == "emergency_stop"
    data = read_recording(result.path).data
    # Nothing after the state that carried the stop: the next commands were IDLE.
    assert data["status"].max() & 2 == 0
    assert data["t"].iloc[-1] < 1.6


def test_malformed_datagrams_are_counted_and_never_acted_on(tmp_path):
    with virtual_device("--bad-packets", 0.2, "--seed", 2) as (port, _, device):
        result = _session(port, tmp_path, _hold(2.0))
    assert result.reason == "completed"
    c = result.counters
    bad = c["dropped_short"] + c["dropped_oversized"] + c["dropped_version"] + c["dropped_corrupt"]
    print(
        f"\nmalformed: {bad} dropped of {device['bad_sent']:.0f} sent (short "
        f"{c['dropped_short']}, oversized {c['dropped_oversized']}, version "
        f"{c['dropped_version']}, corrupt {c['dropped_corrupt']}), stale {c['dropped_stale']}"
    )
    # A malformed datagram follows a fifth of the states (the device goes on sending them after
    # the session, to a closed port): all were dropped, by their kind, in turns.
    assert 0.2 * c["periods"] - 5 * math.sqrt(0.16 * c["periods"]) <= bad <= device["bad_sent"]
    for kind in ("dropped_short", "dropped_oversized", "dropped_version", "dropped_corrupt"):
        assert c[kind] >= 0.2 * bad
    # Half of them carried a newer sequence number: taken for fresh, the real state that
    # followed would have been dropped as stale, and a state counted lost.
    assert c["dropped_stale"] == 0 and c["lost"] == 0 and c["invalid"] == 0


class _Reached(Companion):
    """Sets ``event`` once the session's rows pass ``t_s``."""

    name = "reached"

    def __init__(self, t_s):
        self.t_s, self.event = t_s, threading.Event()

    def start(self, session):
        self.session = session

    def rows(self, rows):
        if self.session.column(rows, "t")[-1] >= self.t_s:
            self.event.set()


def test_a_restarted_device_is_not_driven_without_re_arming(tmp_path):
    reached = _Reached(1.5)
    with virtual_device() as (port, first, _):
        outcome = {}
        options = dict(watchdog_periods=20000, companions=[reached])
        thread = threading.Thread(target=lambda: outcome.update(result=_session(
            port, tmp_path, _hold(30.0), **options)))  # fmt: skip
        thread.start()
        # The session is under way (ramped in, holding) when the device dies.
        assert reached.event.wait(timeout=60)
        first.kill()
        first.wait()
        with virtual_device(port=port) as (_, _second, second_counters):
            thread.join(timeout=40)
    result = outcome["result"]
    assert result.reason == "device_restarted"
    # The new device heard only commands armed to the old one: it applied none.
    assert second_counters["wrong_boot"] >= 1
    assert second_counters["watchdog_trips"] == 0


_HOST_SCRIPT = """
import sys
from pathlib import Path
from armweight.io.protocol import Protocol
from armweight.session.companion import Companion
from armweight.session.host import run_session, sagittal_device
from armweight.session.schedule import Segment
from armweight.sim.able import AbleRobot
from armweight.sim.protocols import PositionLaw, nominal_compensation
position = PositionLaw(nominal_compensation(AbleRobot()))
segments = [Segment("position", 60.0, reference="hold", q_to=(0.0,), pose=0, phase="hold")]
print("running", flush=True)
run_session(segments, device=sagittal_device(), uri=sys.argv[1], out=Path(sys.argv[2]),
            controllers={"position": position}, protocol=Protocol("calibration"),
            protocol_name="kill", priority=0,
            progress=lambda done_s, *_: print(f"at {done_s:.3f}", flush=True))
"""


def test_a_killed_host_leaves_a_recoverable_recording_and_a_zeroed_drive(tmp_path):
    from armweight.session.recorder import recover_recording

    out = tmp_path / "killed.parquet"
    with virtual_device() as (port, _, device):
        host = subprocess.Popen([sys.executable, "-c", _HOST_SCRIPT, f"udp://127.0.0.1:{port}",
                                 str(out)], stdout=subprocess.PIPE, text=True)  # fmt: skip
        assert host.stdout.readline().strip() == "running"
        # Killed 3 s into the session: its journal has flushed blocks by then (every 0.25 s).
        while float(host.stdout.readline().split()[1]) < 3.0:
            pass
        os.kill(host.pid, signal.SIGKILL)
        host.wait()
        host.stdout.close()
        time.sleep(0.5)
    # The drive's own watchdog zeroed the torque, within its 20 ms (and a period).
    assert device["watchdog_trips"] == 1
    print(
        f"\nhost killed: the device zeroed its torque {device['longest_trip_s'] * 1e3:.2f} ms "
        f"after the last command"
    )
    # The drive's own watchdog zeroes the torque at its first period 20 ms after the last
    # command; the virtual device is an ordinary process on a shared machine, whose periods
    # jitter by a few milliseconds under load (measured: 21-24 ms).
    assert 0.020 <= device["longest_trip_s"] <= 0.025
    assert not out.exists()
    recovered = read_recording(recover_recording(out))
    # Everything up to the last flushed block, in order, from the start.
    t = recovered.data["t"].to_numpy()
    assert len(t) > 1000 and t[0] == 0.0 and np.all(np.diff(t) > 0)


# --- Equivalence: the same participant through the wire and offline ---------------------------


def _cli(*argv):
    return subprocess.run([sys.executable, "-m", "armweight.cli", *map(str, argv)],
                          capture_output=True, text=True, check=False)  # fmt: skip


def _calibration_through_the_wire(tmp_path, *, poses, hold_s, move_s):
    from armweight.sim.participant import sample_participant

    participant = sample_participant(PARTICIPANT)
    lever = participant.geometry(0.0, rail_offset_m=AbleRobot().rail_offset_m).s
    out = tmp_path / "calib.parquet"
    with virtual_device():
        pass  # the device's startup cost once, so that the timed one below starts warm
    with virtual_device() as (port, _, _device):
        done = _cli("session", "run", "v-calibration", "--subject", "P03", "--device", f"udp://127.0.0.1:{port}",
                    "--set", f"poses={poses}", "--set", f"hold_s={hold_s}", "--set",
                    f"move_s={move_s}", "--l-m", f"{lever:.6f}", *_TOLERANT,
                    "--out", out)  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    assert "ended: completed" in done.stdout
    return participant, out


def _identified(recording):
    from armweight.identify import identify_sagittal

    summary = identify_sagittal(recording).summary()
    return summary[summary["model"] == "jm"].iloc[0]


def _check_calibration(tmp_path, *, poses, hold_s, move_s):
    from armweight.sim.protocols import simulate_calibration

    participant, out = _calibration_through_the_wire(tmp_path, poses=poses, hold_s=hold_s,
                                                     move_s=move_s)  # fmt: skip
    wire = _identified(read_recording(out))
    offline = _identified(simulate_calibration(participant, n_poses=poses, hold_s=hold_s,
                                               move_s=move_s, seed=0))  # fmt: skip
    print(
        f"\nwire: m_eq {wire['m_eq_kg']:.4f} kg, phi {wire['phi_rad']:.4f} rad; offline: m_eq "
        f"{offline['m_eq_kg']:.4f} [{offline['m_eq_lo']:.4f}, {offline['m_eq_hi']:.4f}], phi "
        f"{offline['phi_rad']:.4f} [{offline['phi_lo']:.4f}, {offline['phi_hi']:.4f}]"
    )
    # The session's m_eq and φ_h lie inside the offline identification's 95 % intervals.
    assert offline["m_eq_lo"] <= wire["m_eq_kg"] <= offline["m_eq_hi"], (wire, offline)
    assert offline["phi_lo"] <= wire["phi_rad"] <= offline["phi_hi"], (wire, offline)
    return wire, offline


@pytest.mark.slow
def test_a_short_calibration_through_the_wire_identifies_as_offline(tmp_path):
    # 8 poses of 2.5 s: 30 s of real time, then V's whole protocol below.
    _check_calibration(tmp_path, poses=8, hold_s=2.5, move_s=1.0)


@pytest.mark.slow
def test_v_calibration_through_the_wire_identifies_as_offline(tmp_path):
    # V section 2.1: 20 holds of 5 s over [-85.94°, 39.53°], 2 s moves (140 s of real time).
    _check_calibration(tmp_path, poses=20, hold_s=5.0, move_s=2.0)


@pytest.mark.slow
def test_a_bc_block_through_the_wire_tracks_as_offline(tmp_path):
    # V section 2.3.1: a block of 30 pointing movements under BC, the participant pointing at
    # the LEDs the host lights (115 s of real time). The dynamic tracking MAE is within 10 % of
    # the offline block's, with the same law built from the same files.
    from armweight.control import make_law
    from armweight.evaluate.tracking import tracking_errors
    from armweight.identify import identify_sagittal
    from armweight.io import write_params
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import simulate_block, simulate_calibration

    participant = sample_participant(PARTICIPANT)
    lever = participant.geometry(0.0, rail_offset_m=AbleRobot().rail_offset_m).s
    calibration = simulate_calibration(participant, seed=0)
    params = identify_sagittal(calibration).to_params(l_m=float(lever))
    robot = {"schema_version": 1, "kind": "robot_dynamics", "provenance": {},
             **nominal_compensation(AbleRobot()).to_dict()}  # fmt: skip
    write_params(tmp_path / "p.json", params)
    write_params(tmp_path / "robot.json", robot)
    offline, _ = simulate_block(participant, make_law("bc", params=params, robot=robot),
                                law_name="bc", seed=0)  # fmt: skip
    out = tmp_path / "block.parquet"
    with virtual_device() as (port, _, _device):
        done = _cli("session", "run", "v-block", "--subject", "P03", "--device", f"udp://127.0.0.1:{port}",
                    "--law", "bc", "--params", tmp_path / "p.json", "--robot",
                    tmp_path / "robot.json", "--l-m", f"{lever:.6f}", *_TOLERANT,
                    "--out", out)  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr

    def dynamic_mae(recording):
        table = tracking_errors(recording, participant="P03", law="bc")
        return float(table.loc[table["condition"] == "dynamic", "mae_N"].iloc[0])

    wire, reference = dynamic_mae(read_recording(out)), dynamic_mae(offline)
    print(f"\nBC dynamic MAE: wire {wire:.4f} N, offline {reference:.4f} N")
    assert abs(wire - reference) <= 0.10 * reference, (wire, reference)


@pytest.mark.slow
def test_j_estimation_through_the_wire_identifies_as_offline(tmp_path):
    # J's P1/P2 calibration (sensitivity poses 14 and 20) on the ARMin-like device, the user
    # strapped in at P1 and relaxed (28 s of real time): Full's torques at J's five efficacy
    # poses are within 2 % of the offline calibration's.
    from armweight.arm.model import ArmWeightModel, identify_arm
    from armweight.arm.robot import ArmRobot
    from armweight.sim import arm_protocols as ap
    from armweight.sim.arm_participant import sample_arm_participant

    robot = ArmRobot()
    participant = sample_arm_participant(PARTICIPANT)
    poses = [ap.J_SENSITIVITY_POSES_DEG[13], ap.J_SENSITIVITY_POSES_DEG[19]]
    offline = ap.simulate_arm_calibration(participant, robot, poses=poses, labels=[14, 20],
                                          seed=0)  # fmt: skip
    out = tmp_path / "arm.parquet"
    with virtual_device("--plant", "armin", "--strap-pose", 14) as (port, _, _device):
        done = _cli("session", "run", "j-estimation", "--subject", "P03", "--device", f"udp://127.0.0.1:{port}",
                    *_TOLERANT, "--out", out)  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr

    def torques(recording):
        fit = identify_arm(recording, robot, method="full", poses=[14, 20])
        model = ArmWeightModel(fit.to_params(), robot)
        targets = [ap.anatomical_to_joints(p) for p in ap.J_EFFICACY_POSES_DEG.values()]
        return np.array([model.torque(q) for q in targets])

    wire, reference = torques(read_recording(out, required=("t",))), torques(offline)
    scale = np.abs(reference).max(axis=1, keepdims=True)
    print(
        f"\nFull torques at J's efficacy poses, largest deviation: "
        f"{np.max(np.abs(wire - reference) / scale):.4%} of each pose's largest torque"
    )
    assert np.all(np.abs(wire - reference) <= 0.02 * scale), (wire, reference)


# --- A lab's own driver, loaded by path -------------------------------------------------------


def _compile_driver(tmp_path, source, name):
    import shutil

    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        pytest.fail(
            "no C compiler (cc, gcc or clang): make test needs one (the native core does too)"
        )
    root = Path(__file__).resolve().parent.parent
    library = tmp_path / name
    done = subprocess.run([cc, "-std=c99", "-shared", "-fPIC", "-O2", "-Wall", "-Wextra",
                           "-Werror", f"-I{root / 'cpp' / 'include'}", str(source), "-lm", "-o",
                           str(library)], capture_output=True, text=True, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr
    return library


def test_a_driver_library_loaded_by_path_runs_a_host_clocked_session(tmp_path):
    root = Path(__file__).resolve().parent.parent
    library = _compile_driver(tmp_path, root / "examples" / "pendulum_driver.c", "libpend.so")
    out = tmp_path / "calib.parquet"
    done = _cli("session", "run", "v-calibration", "--subject", "P03", "--driver", library,
                "--device", "pendulum:q0=0.3", "--set", "poses=4", "--set", "hold_s=1", "--set",
                "move_s=0.5", "--set", "approach_s=1", *_TOLERANT, "--out", out)  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    recording = read_recording(out)
    result = recording.meta.extra["session_result"]
    assert result["reason"] == "completed"
    # Host-clocked: the host slept to its own deadlines (a wake-up latency per period), and
    # the driver's state was fresh every period.
    assert result["timing"]["latency"]["count"] == result["periods"] - 1  # all but the first
    assert result["counters"]["fresh"] == result["periods"]
    # The four holds held the pendulum at V's poses.
    poses = np.linspace(np.deg2rad(-85.94), np.deg2rad(39.53), 4)
    data = recording.data
    for k, pose in enumerate(poses):
        held = data[
            (data["pose"] == k) & (data["t"] > data.loc[data["pose"] == k, "t"].min() + 0.5)
        ]
        assert abs(held["q"].mean() - pose) < 0.01


def test_a_driver_library_without_the_entry_point_is_refused_in_one_line(tmp_path):
    source = tmp_path / "empty.c"
    source.write_text("int not_a_driver(void) { return 0; }\n")
    library = _compile_driver(tmp_path, source, "libempty.so")
    done = _cli("session", "run", "v-calibration", "--subject", "P03", "--driver", library,
                "--device", "x", "--out", tmp_path / "o.parquet")  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.strip().endswith("it exports no aw_driver_entry (armweight/device.h)")
    assert len(done.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o.parquet").exists()


def test_ctrl_c_ramps_out_and_keeps_a_complete_recording(tmp_path):
    out = tmp_path / "stopped.parquet"
    with virtual_device() as (port, _, _device):
        session = subprocess.Popen(
            [sys.executable, "-m", "armweight.cli", "session", "run", "v-calibration",
             "--subject", "P03", "--device", f"udp://127.0.0.1:{port}", *map(str, _TOLERANT),
             "--out", str(out)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            env=os.environ | {"PYTHONUNBUFFERED": "1"},
        )  # fmt: skip
        # Stopped once the session reports 5 s done (ramped in, in its first holds).
        seen, done_s = [], 0.0
        while done_s < 5.0:
            line = session.stdout.readline()
            assert line, "".join(seen) + session.stderr.read()
            seen.append(line)
            if progress := re.match(r"\s+(\d+\.\d) / ", line):
                done_s = float(progress.group(1))
        session.send_signal(signal.SIGINT)
        stdout, stderr = session.communicate(timeout=30)
        stdout = "".join(seen) + stdout
    assert session.returncode == 130, stdout + stderr
    assert "ended: stop_requested" in stdout
    recording = read_recording(out)
    assert recording.meta.extra["session_result"]["reason"] == "stop_requested"
    data = recording.data
    # The last rows are the ramp-out (at most 0.5 s, less if the torque was still ramping in),
    # unlabelled, the torque falling to zero.
    tail = data[data["phase"] == -1]
    tau = np.abs(tail["tau_cmd"].to_numpy())
    assert 1 <= len(tail) <= 510 and tau[-1] < 1e-9
    assert np.all(data["phase"].to_numpy()[-len(tail) :] == -1)
    assert not Path(str(out) + ".journal").exists()


@pytest.mark.slow
def test_v_excitation_on_the_robot_alone_identifies_its_dynamics(tmp_path):
    # V(14) from the robot run through the wire: the ABLE-like robot without a user, 30 s of
    # its five-sine excitation; identify-robot reads the recording unchanged, and finds the
    # gravity terms of the offline run of the same protocol (simulate_robot_excitation) within
    # 3 % of the gravity torque.
    from armweight.io import read_params, write_recording
    from armweight.sim.protocols import simulate_robot_excitation

    out = tmp_path / "robot_run.parquet"
    with virtual_device("--no-user") as (port, _, _device):
        done = _cli("session", "run", "v-excitation", "--device", f"udp://127.0.0.1:{port}",
                    "--set", "duration_s=30", *_TOLERANT, "--out", out)  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    offline = write_recording(simulate_robot_excitation(duration_s=30.0, seed=0),
                              tmp_path / "offline_run.parquet")  # fmt: skip
    fits = {}
    for name, recording in (("wire", out), ("offline", offline)):
        params = tmp_path / f"{name}.json"
        identified = _cli("identify-robot", recording, "--out", params)
        assert identified.returncode == 0, identified.stdout + identified.stderr
        fits[name] = read_params(params, kind="robot_dynamics")
    wire, reference = fits["wire"], fits["offline"]
    for key in ("gravity_cos_Nm", "gravity_sin_Nm"):
        print(f"\nV(14) {key}: wire {wire[key]:.4f}, offline {reference[key]:.4f} N m")
        assert abs(wire[key] - reference[key]) <= 0.03 * abs(reference["gravity_cos_Nm"])
