"""Run every ``bench_*.py`` in this folder, print their rows and write ``out/bench/results.json``.

Each benchmark module exposes ``run() -> list[dict]``; every row reports a measured time *and* the
time of a baseline measured in the same run on the same machine, and their ratio, which is what
to compare across machines.

``out/bench/results.json`` is the stable interface: a JSON list with one object per row of every
benchmark run, ``{"case", "seconds", "baseline", "baseline_seconds", "ratio", "benchmark", ...}``
(times in seconds, ``ratio = seconds / baseline_seconds``, ``benchmark`` the module's name, then
the module's own keys). It is replaced atomically once all benchmarks have run, so a failed run
leaves the previous file intact; with NAMEs it holds the rows of those benchmarks only.

Usage: ``make bench`` (or ``.venv/bin/python benchmarks/run.py [NAME...]``, NAME such as
``control`` or ``bench_control``).
"""

import importlib.util
import json
import os
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent / "out" / "bench" / "results.json"
# The keys every row has, in the order they are written.
KEYS = ("case", "seconds", "baseline", "baseline_seconds")


def _load(path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _duration(seconds: float) -> str:
    if seconds >= 1e-2:
        return f"{seconds * 1e3:10.1f} ms"
    if seconds >= 1e-5:
        return f"{seconds * 1e6:10.2f} µs"
    return f"{seconds * 1e9:10.1f} ns"


def _record(row: dict, benchmark: str) -> dict:
    """A module's row with its ratio, in the order of the results file."""
    missing = [key for key in KEYS if key not in row]
    if missing:
        raise KeyError(f"{benchmark}: row {row.get('case')!r} lacks {', '.join(missing)}")
    head = {key: row[key] for key in KEYS}
    head["ratio"] = row["seconds"] / row["baseline_seconds"]
    head["benchmark"] = benchmark
    return head | {key: value for key, value in row.items() if key not in head}


def write_atomically(path: Path, data) -> None:
    """Write ``data`` as JSON to ``path`` through a temporary file in the same folder."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(
        "w", dir=path.parent, prefix=f".{path.name}.", suffix=".tmp", delete=False
    ) as tmp:
        try:
            json.dump(data, tmp, indent=2, ensure_ascii=False)
            tmp.write("\n")
        except BaseException:
            tmp.close()
            os.unlink(tmp.name)
            raise
    os.chmod(tmp.name, 0o644)  # mkstemp's 0600 would make the results private
    os.replace(tmp.name, path)


def main(argv=None) -> int:
    wanted = set(argv if argv is not None else sys.argv[1:])
    records = []
    for path in sorted(HERE.glob("bench_*.py")):
        if wanted and path.stem.removeprefix("bench_") not in wanted and path.stem not in wanted:
            continue
        module = _load(path)
        print(f"== {path.stem}: {module.__doc__.strip().splitlines()[0]}", flush=True)
        rows = [_record(row, path.stem) for row in module.run()]
        width = max(len(r["case"]) for r in rows)
        for r in rows:
            print(
                f"  {r['case']:<{width}}  {_duration(r['seconds'])}   baseline "
                f"{r['baseline'] + ':':<38}{_duration(r['baseline_seconds'])}   "
                f"ratio {r['ratio']:7.2f}",
                flush=True,
            )
        records.extend(rows)
    write_atomically(RESULTS, records)
    print(f"{len(records)} rows written to {RESULTS.relative_to(HERE.parent)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
