"""What the live view and the MCAP log cost the real-time loop (docs/session.md, "Watching a
session live").

Runs the same short calibration (8 holds of 2 s, 24.5 s, poses over [−60°, 25°]) on the
virtual device, in turn without companions, with ``--live`` (one client that subscribes to
every channel and never reads, one that reads), and with ``--live`` and ``--mcap`` at the
full rate;
prints each session's period figures, overruns, states missed and ring overflows, and what the
clients got. The device and the clients are the tests' (``tests/test_session.py``,
``tests/test_live.py``): real processes and sockets on loopback.

Usage: ``.venv/bin/python scripts/check_live_loop_cost.py [ROUNDS]``
"""

import re
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))

from test_live import FoxgloveClient, _short_calibration
from test_session import virtual_device

from armweight.io import read_recording

SET = ["--set", "poses=8", "--set", "hold_s=2", "--set", "move_s=1", "--set", "approach_s=1"]


def session(folder, protocol, k, *, live, mcap):
    """One session; returns its figures as a line."""
    out = folder / f"s{k}.parquet"
    with virtual_device() as (port, _, _device):
        command = [sys.executable, "-m", "armweight.cli", "session", "run", str(protocol),
                   "--device", f"udp://127.0.0.1:{port}", "--subject", "P03", "--l-m", "0.1613",
                   *SET, "--priority", "0", "--watchdog-periods", "250",
                   "--out", str(out)]  # fmt: skip
        if live:
            command += ["--live", "0"]
        if mcap:
            command += ["--mcap", str(folder / f"s{k}.mcap")]
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                   text=True)  # fmt: skip
        clients = []
        if live:
            found = None
            for line in process.stdout:
                if found := re.search(r"live: ws://127\.0\.0\.1:(\d+)", line):
                    break
            clients = [FoxgloveClient(int(found.group(1)), read=False),
                       FoxgloveClient(int(found.group(1)))]  # fmt: skip
            for client in clients:
                client.start()
                client.subscribed.wait(10)
        _rest, err = process.communicate(timeout=300)
        for client in clients:
            client.closed.set()
            client.join(timeout=10)
    if process.returncode != 0:
        return f"failed ({process.returncode}): {err.strip().splitlines()[-1]}"
    result = read_recording(out).meta.extra["session_result"]
    period, counters = result["timing"]["period"], result["counters"]
    kind = "live+mcap" if mcap else "live" if live else "none"
    line = (f"{kind:9s} {result['periods']} periods, p50 "
            f"{period['p50_s'] * 1e3:.3f} ms, p99.9 {period['p999_s'] * 1e3:.3f} ms, max "
            f"{period['max_s'] * 1e3:.3f} ms, {counters['overruns']} overruns, "
            f"{counters['missed']} missed, {counters['ring_overflows']} ring "
            "overflows")  # fmt: skip
    if live:
        line += (f"; silent client {len(clients[0].messages)}, reader "
                 f"{len(clients[1].messages)} messages")  # fmt: skip
    if mcap:
        size = (folder / f"s{k}.mcap").stat().st_size
        line += f"; MCAP {size / result['periods']:.0f} bytes per period"
    return line


def main(rounds=1):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        protocol = _short_calibration(folder)
        kinds = [(False, False), (True, False), (True, True)] * rounds
        for k, (live, mcap) in enumerate(kinds):
            print(session(folder, protocol, k, live=live, mcap=mcap), flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 1)
