"""`armweight identify` on a 130 000-sample calibration, as a ratio to reading it with pandas.

The file is V's protocol (20 holds of 5 s at 1 kHz with min-jerk moves) cut to 130 000 samples.
In-process cases time the library (read and validate, detect holds, fit JM and no-JM, write the
JSON) against ``pandas.read_csv`` / ``read_parquet`` of the same file; the CLI case times the
installed command against ``python -c "import pandas; pandas.read_csv(...)"``, both including
interpreter start-up and imports. Times are medians of repeated runs.
"""

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from armweight.identify import identify_sagittal
from armweight.io import Recording, read_recording, write_params, write_recording
from armweight.sim import synthetic_calibration

N_SAMPLES = 130_000


def _median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    times.sort()
    return times[len(times) // 2]


def _identify(path, out):
    recording = read_recording(path)
    ident = identify_sagittal(recording)
    write_params(out, ident.to_params(source=path, sha256=recording.sha256))


def run():
    rec = synthetic_calibration(move_s=30.0 / 19.0, seed=0)
    rec = Recording(data=rec.data.iloc[:N_SAMPLES].reset_index(drop=True), meta=rec.meta)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for suffix, reader in ((".csv", pd.read_csv), (".parquet", pd.read_parquet)):
            path = write_recording(rec, tmp / f"calib{suffix}")
            out = tmp / "params.json"
            _identify(path, out)  # warm caches and imports
            baseline = _median_time(lambda p=path, r=reader: r(p), 7)
            measured = _median_time(lambda p=path, o=out: _identify(p, o), 7)
            rows.append(
                {
                    "case": f"identify {suffix} in-process",
                    "seconds": measured,
                    "baseline": f"pandas {reader.__name__}",
                    "baseline_seconds": baseline,
                    "n_samples": N_SAMPLES,
                }
            )
        path = tmp / "calib.csv"
        cli = [str(Path(sys.executable).with_name("armweight")), "identify", str(path)]
        read = [sys.executable, "-c", f"import pandas; pandas.read_csv({str(path)!r})"]
        baseline = _median_time(lambda: subprocess.run(read, check=True), 3)
        measured = _median_time(
            lambda: subprocess.run(cli, check=True, stdout=subprocess.DEVNULL), 3
        )
        rows.append(
            {
                "case": "armweight identify .csv (CLI)",
                "seconds": measured,
                "baseline": "python -c pandas.read_csv",
                "baseline_seconds": baseline,
                "n_samples": N_SAMPLES,
            }
        )
    return rows
