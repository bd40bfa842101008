"""Run every ``bench_*.py`` in this folder and print their results.

Each benchmark module exposes ``run() -> list[dict]``; every row reports a measured time *and* the
time of a baseline measured in the same run on the same machine, and their ratio, which is what
to compare across machines. Results are also written to ``benchmarks/results/<name>.json``.

Usage: ``make bench`` (or ``.venv/bin/python benchmarks/run.py [NAME...]``).
"""

import importlib.util
import json
import platform
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _load(path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _duration(seconds: float) -> str:
    if seconds >= 1e-2:
        return f"{seconds * 1e3:10.1f} ms"
    return f"{seconds * 1e6:10.2f} µs"


def main(argv=None) -> int:
    wanted = set(argv if argv is not None else sys.argv[1:])
    results_dir = HERE / "results"
    results_dir.mkdir(exist_ok=True)
    for path in sorted(HERE.glob("bench_*.py")):
        if wanted and path.stem.removeprefix("bench_") not in wanted and path.stem not in wanted:
            continue
        module = _load(path)
        print(f"== {path.stem}: {module.__doc__.strip().splitlines()[0]}")
        rows = module.run()
        width = max(len(r["case"]) for r in rows)
        for r in rows:
            print(
                f"  {r['case']:<{width}}  {_duration(r['seconds'])}   baseline "
                f"{r['baseline'] + ':':<30}{_duration(r['baseline_seconds'])}   "
                f"ratio {r['seconds'] / r['baseline_seconds']:7.2f}"
            )
        record = {"python": platform.python_version(), "machine": platform.machine(), "rows": rows}
        (results_dir / f"{path.stem}.json").write_text(json.dumps(record, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
