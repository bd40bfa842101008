"""The UDP device protocol (docs/device-protocol.md) against its reference device.

``examples/udp_device.c`` is compiled as a lab would and run as a real process on loopback.
This file talks to it through a codec of its own, written from docs/device-protocol.md with
:mod:`struct` and :func:`zlib.crc32`, not from the C: where the page and the example disagree,
these tests fail. The pendulum's physics (docs/device-protocol.md, "The reference device") is
checked through the torque each period implies, ``I Δdq/Δt + m g c cos q + b dq``, which must
be the torque the protocol says the device applies and the one the state reports in ``tau``.
Timing is asserted only on the device's own clock and on counts: the machine is shared and
noisy.
"""

import itertools
import math
import selectors
import shutil
import signal
import socket
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
COMPILERS = ("cc", "gcc", "clang")

# --- The codec, from docs/device-protocol.md --------------------------------------------------

STATE_MAGIC = 0x54535741  # "AWST"
COMMAND_MAGIC = 0x4D435741  # "AWCM"
VERSION = 1
# Little-endian, no padding: the offset tables of the two packets, field by field.
STATE = struct.Struct("<IHHIIQdQHHI8d8d12d8dII")
COMMAND = struct.Struct("<IHHIHHQQdiI8dII")
STATE_CRC_AT, COMMAND_CRC_AT = 336, 112
ENABLED, ESTOP, FAULT, TORQUE_OFF = 0x1, 0x2, 0x4, 0x8
IDLE, TORQUE = 0, 1
CUE_TARGET = 16

# The reference device's pendulum (docs/device-protocol.md, "The reference device").
MASS_KG, COM_M, INERTIA_KGM2, VISCOUS, G = 1.5, 0.2, 0.08, 0.05, 9.81
TAU_LIMIT_NM = 10.0


def gravity_Nm(q):
    """The pendulum's gravity torque m g c cos q [N m] at q [rad] from the horizontal."""
    return MASS_KG * G * COM_M * np.cos(q)


def decode_state(data: bytes) -> dict:
    """A state datagram's fields; ValueError (one line) if the page says to drop it."""
    if len(data) != STATE.size:
        raise ValueError(f"a state is {STATE.size} bytes, not {len(data)}")
    v = STATE.unpack(data)
    if v[0] != STATE_MAGIC or v[1] != VERSION:
        raise ValueError(f"magic {v[0]:#x} version {v[1]}: not a version-1 state")
    if v[2] != STATE.size:
        raise ValueError(f"size field {v[2]}")
    if v[-2] != zlib.crc32(data[:STATE_CRC_AT]) or v[-1] != 0:
        raise ValueError("CRC mismatch, or reserved2 is not 0")
    return {
        "boot_id": v[3], "status": v[4], "sequence": v[5], "device_time_s": v[6],
        "command_sequence": v[7], "joints": v[8], "forces": v[9], "reserved": v[10],
        "q": v[11:19], "dq": v[19:27], "force": v[27:39], "tau": v[39:47],
    }  # fmt: skip


def encode_command(*, boot_id, mode, sequence, tau=(), state_sequence=0, host_time_s=0.0,
                   cue=0, joints=1, version=VERSION, magic=COMMAND_MAGIC, size=None, crc=None,
                   reserved2=0) -> bytes:  # fmt: skip
    """A command datagram; the keyword arguments after ``cue`` make malformed ones."""
    slots = [*tau, *[0.0] * (8 - len(tau))]
    size = COMMAND.size if size is None else size
    body = COMMAND.pack(magic, version, size, boot_id, mode, joints, sequence, state_sequence,
                        host_time_s, cue, 0, *slots, 0, 0)  # fmt: skip
    crc = zlib.crc32(body[:COMMAND_CRC_AT]) if crc is None else crc
    return body[:COMMAND_CRC_AT] + struct.pack("<II", crc, reserved2)


def test_the_codec_follows_the_pages_tables():
    # The page's offsets: q at 48, dq at 112, force at 176, tau at 272, crc at 336 / 112; its CRC
    # check value.
    assert (STATE.size, COMMAND.size) == (344, 120)
    assert struct.calcsize("<IHHIIQdQHHI") == 48 and struct.calcsize("<IHHIHHQQdiI") == 48
    assert struct.calcsize("<IHHIIQdQHHI8d8d") == 176
    assert struct.calcsize("<IHHIIQdQHHI8d8d12d") == 272
    assert struct.calcsize("<IHHIIQdQHHI8d8d12d8d") == STATE_CRC_AT == STATE.size - 8
    assert zlib.crc32(b"123456789") == 0xCBF43926
    assert struct.pack("<I", STATE_MAGIC) == b"AWST" and struct.pack("<I", COMMAND_MAGIC) == b"AWCM"
    packet = encode_command(boot_id=7, mode=TORQUE, sequence=3, tau=(1.5,))
    assert struct.unpack_from("<d", packet, 48) == (1.5,)
    assert struct.unpack_from("<I", packet, 112) == (zlib.crc32(packet[:112]),)


# --- The device, as a process ------------------------------------------------------------------


@pytest.fixture(scope="module")
def device_program(tmp_path_factory):
    """examples/udp_device.c compiled with the command of docs/device-protocol.md."""
    tools = (shutil.which(name, path=str(BIN)) or shutil.which(name) for name in COMPILERS)
    cc = next((found for found in tools if found is not None), None)
    if cc is None:
        pytest.fail("no C compiler (cc, gcc or clang) on PATH: make test needs one")
    out = tmp_path_factory.mktemp("udp_device") / "udp_device"
    compiled = subprocess.run([
        cc, "-std=c99", "-D_POSIX_C_SOURCE=200809L", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
        f"-I{ROOT / 'cpp' / 'include'}", str(ROOT / "examples" / "udp_device.c"), "-lm",
        "-o", str(out),
    ], capture_output=True, text=True, check=False)  # fmt: skip
    assert compiled.returncode == 0, compiled.stderr
    return out


class Device:
    """The device process and a host socket on loopback that speaks the protocol to it."""

    def __init__(self, program, *args):
        command = [str(program), "0", *map(str, args)]
        self.process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        text=True)  # fmt: skip
        try:
            with selectors.DefaultSelector() as selector:
                selector.register(self.process.stdout, selectors.EVENT_READ)
                if not selector.select(timeout=10.0):
                    pytest.fail("the device printed no 'listening on' line within 10 s")
            self.banner = self.process.stdout.readline()
            prefix = "listening on udp://127.0.0.1:"
            assert self.banner.startswith(prefix) and self.banner.endswith("\n"), self.banner
            self.address = ("127.0.0.1", int(self.banner[len(prefix) :]))
            assert self.address[1] > 0
        except BaseException:
            self.process.kill()
            self.process.communicate()
            raise
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.bind(("127.0.0.1", 0))
        self.sequence = 0  # the last command's
        self.last_state = 0  # the newest state's sequence, as a host keeps it
        self.lost = self.stale = 0
        self.sent_tau = {}  # command sequence -> the torque it carried
        self.hellos = 0
        self.start = time.monotonic()

    def send(self, packet=None, **fields):
        """Send ``packet``, or the next command made of ``fields`` (its sequence counted)."""
        if packet is None:
            self.sequence += 1
            fields.setdefault("state_sequence", self.last_state)
            fields.setdefault("host_time_s", time.monotonic() - self.start)
            packet = encode_command(sequence=self.sequence, **fields)
            self.sent_tau[self.sequence] = fields.get("tau", (0.0,))[0]
        self.socket.sendto(packet, self.address)

    def receive(self, timeout=0.2):
        """The next fresh state, or None after ``timeout`` [s]: stale ones are dropped and gaps
        counted as lost, as the page says a host does."""
        end = time.monotonic() + timeout
        while (left := end - time.monotonic()) > 0:
            self.socket.settimeout(left)
            try:
                data = self.socket.recv(2048)
            except TimeoutError:
                return None
            state = decode_state(data)  # the device must never send one to drop
            if state["sequence"] <= self.last_state:
                self.stale += 1
                continue
            if self.last_state:
                self.lost += state["sequence"] - self.last_state - 1
            self.last_state = state["sequence"]
            return state
        return None

    def hello(self):
        """IDLE commands with boot_id 0 until the first state; that state."""
        for _ in range(50):
            self.send(boot_id=0, mode=IDLE)
            self.hellos += 1
            if (state := self.receive(timeout=0.1)) is not None:
                return state
        pytest.fail("no state in answer to 50 hello commands")

    def run(self, duration_s, command):
        """Answer every state for ``duration_s`` [s] of wall time with ``command(state)``, a
        dict of the command's fields (None: send nothing); the states received."""
        states, end = [], time.monotonic() + duration_s
        while time.monotonic() < end:
            state = self.receive()
            if state is None:
                continue
            states.append(state)
            if (fields := command(state)) is not None:
                self.send(**fields)
        return states

    def stop(self, sig=signal.SIGINT):
        """Signal the device once it has read everything we sent; its exit code and its
        counters line."""
        # The device reads its datagrams in order of arrival: once a state says it applies our
        # last command, everything sent before (from any socket) has been read and counted.
        end = time.monotonic() + 2.0
        while self.sequence and time.monotonic() < end:
            state = self.receive(timeout=0.1)
            if state is not None and state["command_sequence"] == self.sequence:
                break
        self.socket.close()
        self.process.send_signal(sig)
        try:
            out, err = self.process.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            pytest.fail("the device did not exit within 10 s of the signal")
        lines = [line for line in err.splitlines() if line.startswith("received=")]
        assert len(lines) == 1, err
        counters = dict(pair.split("=") for pair in lines[0].split())
        assert out == "", out  # one line on stdout, the banner, already read
        return self.process.returncode, {key: int(value) for key, value in counters.items()}


@pytest.fixture
def device(device_program):
    started = []

    def start(*args):
        started.append(Device(device_program, *args))
        return started[-1]

    yield start
    for d in started:
        d.socket.close()
        if d.process.poll() is None:
            d.process.kill()
            d.process.communicate()


def implied_torques(states):
    """The torque [N m] the pendulum's equation implies over each step between two consecutive
    states (sequence + 1), with the later state: ``[(tau, state), ...]``."""
    out = []
    for a, b in itertools.pairwise(states):
        if b["sequence"] != a["sequence"] + 1:
            continue
        dt = b["device_time_s"] - a["device_time_s"]
        q_mid, dq_mid = (a["q"][0] + b["q"][0]) / 2, (a["dq"][0] + b["dq"][0]) / 2
        tau = INERTIA_KGM2 * (b["dq"][0] - a["dq"][0]) / dt + gravity_Nm(q_mid) + VISCOUS * dq_mid
        out.append((tau, b))
    return out


def counted(counters):
    """received = accepted + every drop: no datagram is left uncounted."""
    drops = sum(v for k, v in counters.items() if k.startswith("dropped_"))
    return counters["received"] == counters["accepted"] + drops


# --- The exchange ------------------------------------------------------------------------------


def test_a_device_sends_nothing_before_a_command(device):
    d = device()
    assert d.receive(timeout=0.3) is None
    code, counters = d.stop()
    assert code == 0
    assert counters["received"] == 0 and counters["sent"] == 0


def test_states_follow_the_documented_layout_and_sequence(device):
    d = device()
    first = d.hello()
    boot_id = first["boot_id"]
    states = [first, *d.run(0.4, lambda s: {"boot_id": s["boot_id"], "mode": IDLE})]
    assert len(states) > 50  # a 1 kHz device over 0.4 s, on a loaded machine
    for s in states:
        assert s["boot_id"] == boot_id != 0
        assert (s["joints"], s["forces"], s["reserved"]) == (1, 1, 0)
        assert s["q"][1:] == (0.0,) * 7 and s["dq"][1:] == (0.0,) * 7
        assert s["force"] == (0.0,) * 12  # F = 0: no user, and the unused slots
        assert s["tau"] == (0.0,) * 8  # IDLE: no torque applied
        assert s["status"] & (ENABLED | ESTOP | FAULT) == 0  # idle
        assert s["command_sequence"] <= d.sequence
    assert first["sequence"] == 1  # the page: the first state is 1
    sequences = np.array([s["sequence"] for s in states])
    times = np.array([s["device_time_s"] for s in states])
    assert np.all(np.diff(sequences) > 0) and np.all(np.diff(times) > 0)
    per_step_s = np.diff(times) / np.diff(sequences)  # one state per 1 ms period
    assert np.all((per_step_s > 0.5e-3) & (per_step_s < 2e-3)), per_step_s
    assert states[-1]["command_sequence"] > 1  # the device echoes our commands
    assert d.stale == 0 and d.lost == sequences[-1] - sequences[0] + 1 - len(states)
    code, counters = d.stop()
    assert code == 0 and counted(counters)
    assert counters["accepted"] == d.sequence and counters["unarmed"] == 0
    assert counters["sent"] >= states[-1]["sequence"]


def test_a_torque_for_another_boot_id_changes_nothing(device):
    d = device()
    boot_id = d.hello()["boot_id"]
    other = boot_id ^ 0x5A5A5A5A or 1
    states = d.run(0.3, lambda s: {"boot_id": other, "mode": TORQUE, "tau": (8.0,)})
    implied = implied_torques(states)
    assert len(implied) > 30
    assert all(s["status"] & ENABLED == 0 and s["tau"] == (0.0,) * 8 for s in states)
    assert max(abs(tau) for tau, _ in implied) < 0.1  # the pendulum falls as with no torque
    assert states[-1]["q"][0] < states[0]["q"][0] - 0.05 and states[-1]["dq"][0] < 0
    code, counters = d.stop()
    assert code == 0 and counted(counters)
    assert counters["unarmed"] == counters["accepted"] - d.hellos  # all but the hellos


def test_an_armed_torque_holds_the_pendulum_against_gravity(device):
    # Gravity compensation m g c cos q with a PD: were the gravity term missing or wrong, the
    # pendulum would settle about m g c / K = 0.29 rad below the angle it is held at.
    d = device()
    boot_id = d.hello()["boot_id"]
    hold, K, D = None, 10.0, 1.5  # rad, N m/rad, N m s/rad

    def holding(s):
        nonlocal hold
        q, dq = s["q"][0], s["dq"][0]
        hold = q if hold is None else hold
        tau = float(gravity_Nm(q)) + K * (hold - q) - D * dq
        return {"boot_id": boot_id, "mode": TORQUE, "tau": (tau,)}

    states = d.run(1.2, holding)
    assert sum(bool(s["status"] & ENABLED) for s in states) > len(states) / 2
    # Near the angle where the device has applied the host's torques for the last 0.2 s. On a
    # loaded machine a stalled host lets the device's watchdog drop the torque at times (the
    # pendulum then falls, as it should, and takes a while to come back): hence the median.
    held, since = [], None
    for s in states:
        since = (since or s["device_time_s"]) if s["status"] & ENABLED else None
        if since is not None and s["device_time_s"] - since >= 0.2:
            held.append(abs(s["q"][0] - hold))
    assert held, "the device was never enabled for 0.2 s on end"
    assert np.median(held) < 0.05
    # Each period the device applied the torque of the command it says it applied (clamped),
    # and reports it: the physics implies the torque the state's tau says.
    for tau, s in implied_torques(states):
        sent = d.sent_tau[s["command_sequence"]]
        applied = min(max(sent, -TAU_LIMIT_NM), TAU_LIMIT_NM) if s["status"] & ENABLED else 0.0
        assert tau == pytest.approx(applied, abs=0.05)
        assert s["tau"] == (applied, *[0.0] * 7)
        assert tau == pytest.approx(s["tau"][0], abs=0.05)
    code, counters = d.stop()
    assert code == 0 and counters["unarmed"] == 0 and counted(counters)


def test_the_torque_is_clamped_to_10_Nm(device):
    d = device()
    boot_id = d.hello()["boot_id"]
    states = d.run(0.15, lambda s: {"boot_id": boot_id, "mode": TORQUE, "tau": (-25.0,)})
    enabled = [(tau, s["tau"][0]) for tau, s in implied_torques(states) if s["status"] & ENABLED]
    assert len(enabled) > 20
    assert np.allclose([tau for tau, _ in enabled], -TAU_LIMIT_NM, atol=0.05)
    assert all(reported == -TAU_LIMIT_NM for _, reported in enabled)  # the clamped torque
    assert d.stop()[0] == 0


def test_the_watchdog_zeroes_the_torque_20_ms_after_the_last_command(device):
    d = device()
    boot_id = d.hello()["boot_id"]
    lift = {"boot_id": boot_id, "mode": TORQUE, "tau": (float(gravity_Nm(0.0)) + 1.0,)}
    held = d.run(0.2, lambda s: lift)
    last = d.sequence
    silent = d.run(0.3, lambda s: None)  # the device goes on sending to us
    assert held and len(silent) > 50
    # From the first state that applies our last command (earlier ones may still have been
    # queued), to the first with the watchdog's bit.
    states = held + silent
    applied = next(i for i, s in enumerate(states) if s["command_sequence"] == last)
    off = [s for s in states[applied:] if s["status"] & TORQUE_OFF]
    assert off and off[-1] is silent[-1] and silent[-1]["status"] & ENABLED == 0
    since = off[0]["device_time_s"] - states[applied]["device_time_s"]
    assert 0.015 <= since <= 0.03, since  # 20 ms of the device's clock, to a period or so
    assert all(s["status"] & TORQUE_OFF for s in silent if s["sequence"] > off[0]["sequence"])
    falling = [tau for tau, s in implied_torques(silent) if s["status"] & TORQUE_OFF]
    assert max(abs(t) for t in falling) < 0.1 and silent[-1]["dq"][0] < 0  # it falls
    assert all(s["tau"] == (0.0,) * 8 for s in off)  # and reports no torque
    # While armed and enabled, it reported the torque the physics implies: the lift's.
    lifted = [(tau, s) for tau, s in implied_torques(held) if s["status"] & ENABLED]
    assert lifted
    for tau, s in lifted:
        assert s["tau"] == (lift["tau"][0], *[0.0] * 7)
        assert tau == pytest.approx(s["tau"][0], abs=0.05)
    # The next valid command clears the bit.
    again = d.run(0.1, lambda s: {"boot_id": boot_id, "mode": IDLE})
    assert any(s["status"] & TORQUE_OFF == 0 for s in again)
    assert d.stop()[0] == 0


def test_malformed_commands_are_counted_and_never_acted_on(device):
    d = device()
    boot_id = d.hello()["boot_id"]
    idle = {"boot_id": boot_id, "mode": IDLE}
    d.run(0.05, lambda s: idle)
    old = encode_command(boot_id=boot_id, mode=IDLE, sequence=d.sequence - 1)
    # Each would apply 8 N m at once (and show a huge command_sequence) if it were acted on.
    bad_sequence = 10**9
    good = encode_command(boot_id=boot_id, mode=TORQUE, sequence=bad_sequence, tau=(8.0,))
    bad = {
        "short": [good[:119], good[:48], b""],
        "oversized": [good + b"\0", good + good],
        "version": [
            encode_command(boot_id=boot_id, mode=TORQUE, sequence=bad_sequence, tau=(8.0,),
                           version=2),
            encode_command(boot_id=boot_id, mode=TORQUE, sequence=bad_sequence, tau=(8.0,),
                           magic=STATE_MAGIC),
        ],
        "corrupt": [
            encode_command(boot_id=boot_id, mode=TORQUE, sequence=bad_sequence, tau=(8.0,),
                           size=112),
            encode_command(boot_id=boot_id, mode=TORQUE, sequence=bad_sequence,
                           tau=(math.nan,)),
            encode_command(boot_id=boot_id, mode=TORQUE, sequence=bad_sequence, tau=(8.0,),
                           joints=9),
            encode_command(boot_id=boot_id, mode=7, sequence=bad_sequence, tau=(8.0,)),
            encode_command(boot_id=boot_id, mode=TORQUE, sequence=bad_sequence, tau=(8.0,),
                           reserved2=1),
        ],
    }  # fmt: skip
    # One flipped bit in each of the 120 bytes: the magic and version bytes make another
    # version, every other byte (size field, body, CRC, reserved2) a corrupt one.
    for i in range(len(good)):
        flipped = bytearray(good)
        flipped[i] ^= 1 << (i % 8)
        bad["version" if i < 6 else "corrupt"].append(bytes(flipped))
    packets = [p for kind in bad.values() for p in kind]
    # Sent from another socket, in small bursts between valid IDLE commands from ours.
    states = []
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as intruder:
        intruder.bind(("127.0.0.1", 0))
        for burst in range(0, len(packets), 10):
            for packet in packets[burst : burst + 10]:
                intruder.sendto(packet, d.address)
            states += d.run(0.01, lambda s: idle)
        d.send(old)  # a valid command from us, but older than the last: stale
        states += d.run(0.05, lambda s: idle)
        intruder.settimeout(0.05)
        with pytest.raises(TimeoutError):
            intruder.recv(2048)  # the states still come to us, none to the intruder
    assert len(states) > 50
    assert all(s["command_sequence"] < bad_sequence for s in states)
    assert all(s["status"] & ENABLED == 0 and s["tau"] == (0.0,) * 8 for s in states)
    assert max(abs(tau) for tau, _ in implied_torques(states)) < 0.1
    code, counters = d.stop()
    assert code == 0 and counted(counters)
    assert counters["dropped_short"] == len(bad["short"])
    assert counters["dropped_oversized"] == len(bad["oversized"])
    assert counters["dropped_version"] == len(bad["version"])
    assert counters["dropped_corrupt"] == len(bad["corrupt"])
    assert counters["dropped_stale"] == 1
    assert counters["accepted"] == d.sequence  # ours: every valid, fresh command


def test_the_emergency_stop_appears_after_the_given_time_and_stays(device):
    d = device(0.5)
    boot_id = d.hello()["boot_id"]
    lift = {"boot_id": boot_id, "mode": TORQUE, "tau": (float(gravity_Nm(0.0)),)}
    states = d.run(0.9, lambda s: lift)
    stopped = [i for i, s in enumerate(states) if s["status"] & ESTOP]
    assert stopped, "no state with AW_STATUS_ESTOP"
    first, before = states[stopped[0]], states[stopped[0] - 1]
    # The device's clock, from its start (loose above: a loaded host may lose a few states).
    assert before["device_time_s"] < 0.5 <= first["device_time_s"] < 0.55
    assert stopped == list(range(stopped[0], len(states)))  # latched
    assert any(s["status"] & ENABLED for s in states[: stopped[0]])
    after = [tau for tau, s in implied_torques(states) if s["status"] & ESTOP]
    assert all(s["status"] & ENABLED == 0 for s in states[stopped[0] :])
    assert all(s["tau"] == (0.0,) * 8 for s in states[stopped[0] :])
    assert max(abs(t) for t in after) < 0.1  # no torque once it is pressed
    assert d.stop()[0] == 0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_ends_the_device_with_its_counters(device, sig):
    d = device()
    d.hello()
    d.run(0.05, lambda s: {"boot_id": s["boot_id"], "mode": IDLE, "cue": CUE_TARGET + 2})
    code, counters = d.stop(sig)
    assert code == 0
    assert {"received", "accepted", "dropped_short", "dropped_oversized", "dropped_version",
            "dropped_corrupt", "dropped_stale", "sent"} <= counters.keys()  # fmt: skip
    assert counters["sent"] > 0 and counted(counters)
