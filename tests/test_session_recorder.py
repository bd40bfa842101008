"""Tests of the session recorder: its journal, the final recording, recovery after a crash.

The oracle is the rows appended, each a known function of its row index (``t = i * 1e-3``),
compared value by value with what :func:`read_recording` reads back; the journal's batch
boundaries for the truncation tests are the journal's sizes after each ``append``, measured on
the file, not taken from the recorder.
"""

import errno
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

import armweight.session.recorder as recorder_module
from armweight import ArmweightError, RecordingError
from armweight.io import Protocol, RecordingMeta, read_recording, sidecar_path
from armweight.session.recorder import (
    SessionRecorder,
    journal_paths,
    recover_command,
    recover_recording,
)

COLUMNS = ("t", "q", "dq", "F", "pose", "law_mode", "saturated")
INTEGERS = ("pose", "law_mode", "saturated")
META = RecordingMeta(
    sample_rate_hz=1000.0,
    l_m=0.3,
    subject="P01",
    device="test bench",
    protocol=Protocol("block", law="ffcm"),
    extra={"host": {"version": 1}},
)


def rows_of(index):
    """The rows numbered ``index`` (an int array): every value a function of the index."""
    i = np.asarray(index, dtype=float)
    return np.column_stack(
        [
            i * 1e-3,  # t [s] at 1 kHz
            0.5 * np.sin(i * 1e-3),  # q [rad]
            0.5 * np.cos(i * 1e-3),  # dq [rad/s]
            5.0 + i * 1e-4,  # F [N]
            np.where((i // 100) % 2 == 0, -1.0, (i // 200) % 3),  # pose
            (i // 1000) % 3,  # law_mode
            (i % 7 == 0).astype(float),  # saturated
        ]
    )


def blocks(sizes):
    """Consecutive blocks of the given sizes."""
    start = 0
    for n in sizes:
        yield rows_of(np.arange(start, start + n))
        start += n


def check_rows(recording, n):
    """The recording holds exactly rows 0..n-1, integer columns as int64."""
    expected = rows_of(np.arange(n))
    assert len(recording.data) == n
    for k, column in enumerate(COLUMNS):
        values = recording.data[column].to_numpy()
        if column in INTEGERS:
            assert values.dtype == np.int64, column
        else:
            assert values.dtype == np.float64, column
        np.testing.assert_array_equal(values, expected[:, k], err_msg=column)


def new_recorder(path, **options):
    options = {"meta": META, "integer_columns": INTEGERS, **options}
    return SessionRecorder(path, COLUMNS, **options)


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_round_trip_in_blocks(tmp_path, suffix):
    path = tmp_path / f"block{suffix}"
    sizes = [250, 0, 1, 249, 250, 37, 500]
    with new_recorder(path, constant_text={"law": "ffcm"}) as rec:
        for block in blocks(sizes):
            rec.append(block)
        assert rec.journal.exists()
        assert rec.rows == sum(sizes)
        rec.close(extra={"timing": {"p99_period_s": 1.02e-3, "overruns": 0}})
    recording = read_recording(path, required=("t", "q", "F"))
    check_rows(recording, sum(sizes))
    assert list(recording.data.columns) == [*COLUMNS, "law"]
    assert set(recording.data["law"]) == {"ffcm"}
    sidecar = json.loads(sidecar_path(path).read_text(encoding="utf-8"))
    assert sidecar == {**META.to_dict(), "timing": {"p99_period_s": 1.02e-3, "overruns": 0}}
    assert recording.meta.protocol == META.protocol
    assert recording.meta.extra["host"] == {"version": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([path.name, "block.json"])


def test_a_long_session_is_converted_chunk_by_chunk(tmp_path, monkeypatch):
    # Chunks of 100 rows against blocks of 37: every chunk boundary falls inside a block.
    monkeypatch.setattr(recorder_module, "_CHUNK_ROWS", 100)
    path = tmp_path / "long.parquet"
    with new_recorder(path) as rec:
        for block in blocks([37] * 30):
            rec.append(block)
    check_rows(read_recording(path), 37 * 30)
    assert pq.ParquetFile(path).metadata.num_row_groups == 10  # 1110 rows in >= 100-row chunks


def test_time_going_back_across_a_chunk_boundary_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(recorder_module, "_CHUNK_ROWS", 100)
    path = tmp_path / "back.parquet"
    first, second = blocks([100, 100])
    second[0, 0] = first[-1, 0]  # row 100 repeats the time of row 99, in the next chunk
    rec = new_recorder(path)
    rec.append(first)
    rec.append(second)
    with pytest.raises(RecordingError, match=r"not strictly increasing.*journal is kept") as info:
        rec.close()
    assert "\n" not in str(info.value)
    assert not path.exists() and rec.journal.exists()


def test_invalid_rows_keep_the_journal(tmp_path):
    path = tmp_path / "nan.parquet"
    block = rows_of(np.arange(300))
    block[123, COLUMNS.index("F")] = np.nan
    rec = new_recorder(path)
    rec.append(block)
    with pytest.raises(RecordingError, match=r"'F'.*row 123.*journal is kept"):
        rec.close()
    assert not path.exists() and not sidecar_path(path).exists()
    assert all(p.exists() for p in journal_paths(path))


def test_an_integer_column_with_a_fraction_is_refused(tmp_path):
    path = tmp_path / "frac.parquet"
    block = rows_of(np.arange(300))
    block[42, COLUMNS.index("law_mode")] = 0.5
    rec = new_recorder(path)
    rec.append(block)
    with pytest.raises(RecordingError, match=r"integer column 'law_mode' holds 0.5 at row 42"):
        rec.close()


# The child appends blocks of 250 rows as fast as it can, with an fsync after every block, and
# reports each block on stdout once its append returned; the parent kills it mid-session.
CRASH_SCRIPT = """
import sys
import numpy as np
from armweight.io import RecordingMeta
from armweight.session.recorder import SessionRecorder

columns = ("t", "q", "dq", "F", "pose", "law_mode", "saturated")
rec = SessionRecorder(sys.argv[1], columns, meta=RecordingMeta(sample_rate_hz=1000.0),
                      integer_columns=("pose", "law_mode", "saturated"), flush_every_s=1e-4)
for k in range(100000):
    i = np.arange(250 * k, 250 * (k + 1), dtype=float)
    rec.append(np.column_stack([
        i * 1e-3, 0.5 * np.sin(i * 1e-3), 0.5 * np.cos(i * 1e-3), 5.0 + i * 1e-4,
        np.where((i // 100) % 2 == 0, -1.0, (i // 200) % 3), (i // 1000) % 3,
        (i % 7 == 0).astype(float)]))
    print(k, flush=True)
"""


def test_recovery_after_sigkill(tmp_path):
    path = tmp_path / "crash.parquet"
    child = subprocess.Popen(
        [sys.executable, "-c", CRASH_SCRIPT, str(path)], stdout=subprocess.PIPE, text=True
    )
    try:
        reported = -1
        deadline = time.monotonic() + 60
        while reported < 20 and time.monotonic() < deadline:
            line = child.stdout.readline()
            if not line:
                break
            reported = int(line)
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.kill()
        child.wait()
        child.stdout.close()
    assert child.returncode == -signal.SIGKILL
    assert reported >= 20, "the child did not record 20 blocks"
    assert not path.exists()
    recover_recording(path)
    recording = read_recording(path, required=("t", "q", "F"))
    n = len(recording.data)
    # Every block whose append returned is there; a block being written may be, whole or not.
    assert n % 250 == 0
    assert n >= 250 * (reported + 1)
    check_rows(recording, n)
    recovered = recording.meta.extra["recovered"]
    assert recovered["rows"] == n and recovered["batches"] == n // 250
    assert not any(p.exists() for p in journal_paths(path))


def test_an_exception_in_the_with_block_leaves_a_recoverable_journal(tmp_path):
    path = tmp_path / "failed.parquet"
    with pytest.raises(RuntimeError, match="the ring broke"), new_recorder(path) as rec:
        for block in blocks([250, 250, 100]):
            rec.append(block)
        raise RuntimeError("the ring broke")
    assert not path.exists() and not sidecar_path(path).exists()
    journal, description = journal_paths(path)
    assert journal.exists() and description.exists()
    assert recover_recording(path) == path
    recording = read_recording(path)
    check_rows(recording, 600)
    assert recording.meta.extra["recovered"] == {
        "rows": 600,
        "batches": 3,
        "journal_bytes": recording.meta.extra["recovered"]["journal_bytes"],
        "dropped_bytes": 0,
    }
    assert recording.meta.subject == "P01" and recording.meta.protocol == META.protocol


def test_a_truncated_journal_recovers_its_complete_batches(tmp_path):
    source = tmp_path / "source.parquet"
    sizes = [250, 120, 250, 80]
    ends = []  # the journal's size after each append: where each batch ends
    with pytest.raises(KeyboardInterrupt), new_recorder(source) as rec:
        ends.append(rec.journal.stat().st_size)  # the stream's schema
        for block in blocks(sizes):
            rec.append(block)
            ends.append(rec.journal.stat().st_size)
        raise KeyboardInterrupt
    journal, description = journal_paths(source)
    data = journal.read_bytes()
    rows_after = np.cumsum([0, *sizes])
    cuts = sorted({ends[1] - 1, ends[1], ends[1] + 1, ends[1] + 7, ends[2] - 1, ends[3] + 300,
                   ends[4] - 1, ends[4], len(data)})  # fmt: skip
    for cut in cuts:
        path = tmp_path / f"cut_{cut}.parquet"
        target, target_description = journal_paths(path)
        target.write_bytes(data[:cut])
        target_description.write_bytes(description.read_bytes())
        complete = sum(end <= cut for end in ends[1:])
        if complete == 0:
            with pytest.raises(RecordingError, match="no complete block"):
                recover_recording(target)
            continue
        recover_recording(target)  # the journal's own path is accepted too
        recording = read_recording(path)
        check_rows(recording, rows_after[complete])
        recovered = recording.meta.extra["recovered"]
        assert recovered["batches"] == complete
        assert recovered["journal_bytes"] == cut
        assert recovered["dropped_bytes"] == (cut - ends[complete] if cut < len(data) else 0)


@pytest.mark.parametrize("keep", [0, 50])
def test_a_journal_without_a_complete_batch_is_refused(tmp_path, keep):
    path = tmp_path / "empty.parquet"
    with pytest.raises(KeyboardInterrupt), new_recorder(path) as rec:
        rec.append(rows_of(np.arange(10)))
        raise KeyboardInterrupt
    journal = journal_paths(path)[0]
    header = journal.read_bytes()[:keep]  # nothing, or part of the stream's schema
    journal.write_bytes(header)
    with pytest.raises(RecordingError, match=r"no complete block.*journal is kept") as info:
        recover_recording(path)
    assert "\n" not in str(info.value)
    assert not path.exists() and journal.exists()


def test_no_journal_is_refused(tmp_path):
    with pytest.raises(ArmweightError, match="no session journal"):
        recover_recording(tmp_path / "never.parquet")


def test_a_stale_journal_is_refused(tmp_path):
    path = tmp_path / "stale.parquet"
    with pytest.raises(KeyboardInterrupt), new_recorder(path) as rec:
        rec.append(rows_of(np.arange(10)))
        raise KeyboardInterrupt
    with pytest.raises(ArmweightError, match=r"armweight session recover .*another path") as info:
        new_recorder(path)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("existing", ["final", "sidecar"])
def test_an_existing_recording_is_refused(tmp_path, existing):
    path = tmp_path / "done.csv"
    (path if existing == "final" else sidecar_path(path)).write_text("t,q,F\n")
    with pytest.raises(ArmweightError, match="exists; pass another path"):
        new_recorder(path)
    assert not any(p.exists() for p in journal_paths(path))


def test_append_checks_its_block(tmp_path):
    rec = new_recorder(tmp_path / "checks.parquet")
    with pytest.raises(ArmweightError, match="float64 numpy array, got float32"):
        rec.append(rows_of(np.arange(5)).astype(np.float32))
    with pytest.raises(ArmweightError, match="float64 numpy array, got list"):
        rec.append(rows_of(np.arange(5)).tolist())
    with pytest.raises(ArmweightError, match=r"shape \(n, 7\), got \(5, 6\)"):
        rec.append(rows_of(np.arange(5))[:, :6])
    with pytest.raises(ArmweightError, match=r"shape \(n, 7\), got \(7,\)"):
        rec.append(rows_of(np.arange(1))[0])
    rec.append(rows_of(np.arange(5))[::-1][::-1])  # a non-contiguous view is fine
    rec.append(np.asfortranarray(rows_of(np.arange(5, 10))))
    rec.close()
    check_rows(read_recording(tmp_path / "checks.parquet"), 10)
    with pytest.raises(ArmweightError, match="closed"):
        rec.append(rows_of(np.arange(10, 15)))
    with pytest.raises(ArmweightError, match="already closed"):
        rec.close()


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"columns": ("t", "q")}, r"lack \['F'\]"),
        ({"integer_columns": ("cue",)}, r"integer_columns \['cue'\] are not in columns"),
        ({"constant_text": {"F": "x"}}, "also a float column"),
        ({"constant_text": {"law": 3}}, "must be text"),
        ({"columns": ("t", "q", "F", "q")}, "given twice"),
        ({"flush_every_s": -1}, "flush_every_s"),
        ({"meta": {"sample_rate_hz": 1000}}, "meta must be a RecordingMeta"),
        ({"path": "x.txt"}, "not '.txt'"),
    ],
)
def test_the_constructor_refuses_what_close_could_not_write(tmp_path, options, message):
    options = {"path": tmp_path / "opts.parquet", "columns": ("t", "q", "F"), "meta": META,
               **options}  # fmt: skip
    path, columns = tmp_path / options.pop("path"), options.pop("columns")
    with pytest.raises(ArmweightError, match=message):
        SessionRecorder(path, columns, **options)
    assert not any(p.exists() for p in journal_paths(path))


def test_extra_may_not_replace_a_named_field(tmp_path):
    rec = new_recorder(tmp_path / "extra.parquet")
    rec.append(rows_of(np.arange(5)))
    with pytest.raises(ArmweightError, match=r"sidecar field\(s\) \['subject'\]"):
        rec.close(extra={"subject": "P02"})
    with pytest.raises(ArmweightError, match="cannot be written as JSON"):
        rec.close(extra={"overruns": float("nan")})
    rec.append(rows_of(np.arange(5, 10)))  # still open: nothing was lost
    rec.close(extra={"overruns": 0})
    recording = read_recording(tmp_path / "extra.parquet")
    check_rows(recording, 10)
    assert recording.meta.extra["overruns"] == 0


def test_recover_command(tmp_path, capsys):
    path = tmp_path / "cli.parquet"
    with pytest.raises(KeyboardInterrupt), new_recorder(path) as rec:
        rec.append(rows_of(np.arange(250)))
        raise KeyboardInterrupt

    class Args:
        pass

    args = Args()
    args.path = str(path)
    assert recover_command(args) == 0
    assert capsys.readouterr().out == f"recovered 250 rows (1 block) into {path}\n"


def test_a_failed_write_ends_the_journal_and_keeps_what_came_before(tmp_path, monkeypatch):
    path = tmp_path / "full.parquet"
    rec = new_recorder(path)
    rec.append(rows_of(np.arange(250)))
    real_write = os.write

    def disk_full(fd, data):  # the kernel takes half the block, then the disk is full
        if len(data) > 1000:
            real_write(fd, bytes(data[: len(data) // 2]))
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "write", disk_full)
    with pytest.raises(ArmweightError, match=r"No space left.*the 250 rows before are kept"):
        rec.append(rows_of(np.arange(250, 500)))
    monkeypatch.setattr(os, "write", real_write)
    with pytest.raises(ArmweightError, match="closed"):
        rec.append(rows_of(np.arange(500, 750)))
    recover_recording(path)
    recording = read_recording(path)
    check_rows(recording, 250)
    assert recording.meta.extra["recovered"]["dropped_bytes"] > 0
