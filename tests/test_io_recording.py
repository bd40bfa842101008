"""Tests of the recording reader/writer, the atomic writers behind it and the parameter files."""

import hashlib
import io
import json
import math
import pathlib
import re

import numpy as np
import pandas as pd
import pytest

from armweight import ArmweightError, RecordingError
from armweight.io import (
    SCHEMA_VERSION,
    Protocol,
    Recording,
    RecordingMeta,
    read_params,
    read_recording,
    sidecar_path,
    validate_recording,
    write_params,
    write_recording,
)
from armweight.sim import synthetic_calibration

FLOAT_COLUMNS = ("t", "q", "F", "emg_biceps")

META = RecordingMeta(
    sample_rate_hz=1000.0,
    l_m=0.3,
    subject="P01",
    device="test bench",
    notes="round trip",
    extra={"truth": {"m_eq_kg": 1.93, "phi_rad": [0.21]}, "operator": "A. B.", "trial": 3},
)


# --------------------------------------------------------------------------------- helpers


def csv(*rows: str) -> str:
    """CSV text from its lines."""
    return "\n".join(rows) + "\n"


def write_file(path: pathlib.Path, content) -> pathlib.Path:
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


def read_error(path) -> str:
    """The message of the RecordingError that reading ``path`` must raise."""
    with pytest.raises(RecordingError) as info:
        read_recording(path)
    assert type(info.value) is RecordingError
    return str(info.value)


def assert_names(message: str, needles) -> None:
    """Each needle occurs in ``message``, not followed by a digit ("row 1" is not "row 12")."""
    for needle in needles:
        assert re.search(re.escape(needle) + r"(?!\d)", message), (needle, message)


def assert_bit_equal(expected, actual) -> None:
    expected = np.asarray(expected, dtype=np.float64)
    actual = np.asarray(actual)
    assert actual.dtype == np.float64
    assert actual.shape == expected.shape
    np.testing.assert_array_equal(actual.view(np.uint64), expected.view(np.uint64))


def listing(folder: pathlib.Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.fixture
def table() -> pd.DataFrame:
    """A recording whose floats exercise every digit: random, subnormal, -0.0, huge, tiny."""
    rng = np.random.default_rng(20240611)
    n = 3000
    t = (np.arange(n) + rng.uniform(-0.3, 0.3, n)) / 1000.0
    q = rng.uniform(-1.5, 0.7, n)
    F = 19.0 * np.cos(q + 0.21) + rng.standard_normal(n) * 0.25
    F[:8] = [5e-324, -0.0, 1e300, -1e-300, 1 / 3, 0.1 + 0.2, np.nextafter(1.0, 2.0), 2.0**-1022]
    emg = rng.standard_normal(n) * 1e-5
    pose = np.where(rng.random(n) < 0.3, -1, rng.integers(0, 20, n))
    law = np.where(pose >= 0, "hold", "move")
    return pd.DataFrame({"t": t, "q": q, "F": F, "pose": pose, "emg_biceps": emg, "law": law})


# ------------------------------------------------------------------------------ round trip


@pytest.mark.parametrize("suffix", [".csv", ".parquet", ".pq"])
def test_round_trip_is_bit_exact_with_sidecar(tmp_path, table, suffix):
    path = tmp_path / f"calib_P01{suffix}"
    assert write_recording(table, path, meta=META) == path

    assert listing(tmp_path) == sorted([path.name, "calib_P01.json"])
    assert json.loads((tmp_path / "calib_P01.json").read_text(encoding="utf-8")) == {
        "sample_rate_hz": 1000.0,
        "l_m": 0.3,
        "subject": "P01",
        "device": "test bench",
        "notes": "round trip",
        "truth": {"m_eq_kg": 1.93, "phi_rad": [0.21]},
        "operator": "A. B.",
        "trial": 3,
    }

    rec = read_recording(path)
    assert list(rec.data.columns) == list(table.columns)
    for column in FLOAT_COLUMNS:
        assert_bit_equal(table[column], rec.data[column])
    assert rec.data["pose"].dtype == np.int64
    np.testing.assert_array_equal(rec.data["pose"].to_numpy(), table["pose"].to_numpy())
    assert rec.data["law"].tolist() == table["law"].tolist()
    assert rec.meta == META
    assert rec.meta.extra == {
        "truth": {"m_eq_kg": 1.93, "phi_rad": [0.21]},
        "operator": "A. B.",
        "trial": 3,
    }
    assert rec.source == path
    assert rec.name == path.name
    assert rec.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_round_trip_of_a_synthetic_recording(tmp_path, suffix):
    original = synthetic_calibration(n_poses=4, hold_s=1.0, move_s=0.5, pose_labels=True, seed=3)
    path = write_recording(original, tmp_path / f"synth{suffix}")
    rec = read_recording(path)
    for column in ("t", "q", "F"):
        assert_bit_equal(original.data[column], rec.data[column])
    np.testing.assert_array_equal(rec.pose, original.pose)
    assert rec.meta == original.meta
    assert rec.meta.extra["truth"]["m_eq_kg"] == 1.93


def test_meta_argument_overrides_the_recordings_own(tmp_path):
    original = synthetic_calibration(n_poses=4, hold_s=1.0, move_s=0.5, seed=3)
    other = RecordingMeta(sample_rate_hz=1000.0, subject="override")
    write_recording(original, tmp_path / "r.csv", meta=other)
    assert read_recording(tmp_path / "r.csv").meta == other


def test_no_metadata_writes_no_sidecar(tmp_path, table):
    path = write_recording(table, tmp_path / "bare.csv")
    assert listing(tmp_path) == ["bare.csv"]
    assert read_recording(path).meta == RecordingMeta()


@pytest.mark.parametrize(
    ("recording", "sidecar"),
    [
        ("data/calib_P01.csv", "data/calib_P01.json"),
        ("data/calib_P01.parquet", "data/calib_P01.json"),
        ("calib.pq", "calib.json"),
        ("/abs/run.2024-06-11.csv", "/abs/run.2024-06-11.json"),
    ],
)
def test_sidecar_path_is_stem_dot_json(recording, sidecar):
    assert sidecar_path(recording) == pathlib.Path(sidecar)
    assert sidecar_path(pathlib.Path(recording)) == pathlib.Path(sidecar)


def test_reader_cleans_dtypes(tmp_path):
    path = write_file(tmp_path / "ints.csv", csv("t,q,F,pose", "0,0,1,0.0", "1,1,2,-1.0"))
    data = read_recording(path).data
    assert [str(data[c].dtype) for c in data.columns] == ["float64", "float64", "float64", "int64"]
    assert data["pose"].tolist() == [0, -1]


def test_recording_accessors(tmp_path):
    path = write_file(
        tmp_path / "acc.csv", csv("t,q,F,emg_biceps,emg_triceps", "0,0.1,1,0,0", "1,0.2,2,0,0")
    )
    rec = read_recording(path)
    np.testing.assert_array_equal(rec.t, [0.0, 1.0])
    np.testing.assert_array_equal(rec.q, [0.1, 0.2])
    np.testing.assert_array_equal(rec.F, [1.0, 2.0])
    assert rec.pose is None
    assert rec.emg_channels == ["emg_biceps", "emg_triceps"]
    assert isinstance(rec, Recording)


# ---------------------------------------------------------------------- table validation

BAD_TABLES = [
    pytest.param(
        csv("t,q", "0.0,0.1", "0.001,0.2"), ["missing required column", "['F']"], id="missing-F"
    ),
    pytest.param(
        csv("time,q,force", "0.0,0.1,5.0", "0.001,0.2,5.1"),
        ["missing required column", "['t', 'F']", "found ['time', 'q', 'force']"],
        id="missing-t-and-F",
    ),
    pytest.param(
        csv("t,q,F", "0.0,0.1,5.0", "0.001,abc,5.1", "0.002,0.3,5.2"),
        ["column 'q' is not numeric", "row 1", "'abc'"],
        id="non-numeric-q",
    ),
    pytest.param(
        csv("t,q,F", "0.0,0.1,5.0", "0.001,0.2,5.1", "0.002,0.3,5.2 N"),
        ["column 'F' is not numeric", "row 2", "'5.2 N'"],
        id="non-numeric-F-with-unit",
    ),
    pytest.param(
        csv("t,q,F", "0.0,0.1,5.0", "0.001,0.2,", "0.002,0.3,5.2"),
        ["column 'F'", "NaN", "row 1"],
        id="empty-cell",
    ),
    pytest.param(
        csv("t,q,F", "0.0,0.1,5.0", "0.001,0.2,5.1", "0.002,nan,5.2"),
        ["column 'q'", "NaN", "row 2"],
        id="nan",
    ),
    pytest.param(
        csv("t,q,F", "0.0,0.1,5.0", "0.001,0.2,inf", "0.002,0.3,5.2"),
        ["column 'F'", "inf", "row 1"],
        id="inf",
    ),
    pytest.param(
        csv("t,q,F", "0.0,0.1,5.0", "0.001,0.2,5.1", "0.002,-inf,5.2"),
        ["column 'q'", "inf", "row 2"],
        id="minus-inf",
    ),
    pytest.param(
        csv("t,q,F", "0.0,0.1,5.0", "0.001,0.2,5.1", "0.001,0.3,5.2", "0.003,0.4,5.3"),
        ["'t' is not strictly increasing", "row 2"],
        id="time-repeated",
    ),
    pytest.param(
        csv("t,q,F", "0.0,0.1,5.0", "0.001,0.2,5.1", "0.002,0.3,5.2", "0.0015,0.4,5.3"),
        ["'t' is not strictly increasing", "row 3"],
        id="time-decreasing",
    ),
    pytest.param(
        csv("t,q,F", "0.0,-85.94,5.0", "0.001,-20.0,5.1", "0.002,39.53,5.2"),
        ["column 'q' looks like degrees", "radians"],
        id="q-in-degrees",
    ),
    pytest.param(
        csv("t,q,F,q_shoulder", "0.0,0.1,5.0,45.0", "0.001,0.2,5.1,90.0"),
        ["column 'q_shoulder' looks like degrees"],
        id="q_-channel-in-degrees",
    ),
    pytest.param(
        csv("t,q,F,pose", "0.0,0.1,5.0,0", "0.001,0.2,5.1,1.5", "0.002,0.3,5.2,1"),
        ["column 'pose'", "integers", "row 1"],
        id="pose-non-integer",
    ),
    pytest.param(
        csv("t,q,F,pose", "0.0,0.1,5.0,0", "0.001,0.2,5.1,-1", "0.002,0.3,5.2,-2"),
        ["column 'pose'", "−1 while moving", "row 2"],
        id="pose-below-minus-one",
    ),
    pytest.param(
        csv("t,q,F,pose", "0.0,0.1,5.0,0", "0.001,0.2,5.1,hold"),
        ["column 'pose' is not numeric", "row 1"],
        id="pose-text",
    ),
    pytest.param(
        csv("t,q,F,emg_biceps", "0.0,0.1,5.0,0.01", "0.001,0.2,5.1,", "0.002,0.3,5.2,0.02"),
        ["column 'emg_biceps'", "NaN", "row 1"],
        id="emg-nan",
    ),
    pytest.param(
        csv("t,q,F,emg_triceps", "0.0,0.1,5.0,clip", "0.001,0.2,5.1,0.01"),
        ["column 'emg_triceps' is not numeric", "row 0"],
        id="emg-non-numeric",
    ),
    pytest.param(
        csv("t,q,F,emg_triceps", "0.0,0.1,5.0,0.01", "0.001,0.2,5.1,inf"),
        ["column 'emg_triceps'", "inf", "row 1"],
        id="emg-inf",
    ),
    pytest.param(csv("t,q,F", "0.0,0.1,5.0"), ["1 data row", "at least 2"], id="one-row"),
    pytest.param(csv("t,q,F"), ["0 data row"], id="header-only"),
    pytest.param(
        csv("t,q,F", "0.0,0.1,5.0", "0.001,0.2,5.1,7,8"), ["cannot be read as CSV"], id="ragged"
    ),
]


@pytest.mark.parametrize(("body", "needles"), BAD_TABLES)
def test_invalid_table_raises_recording_error(tmp_path, body, needles):
    path = write_file(tmp_path / "rec.csv", body)
    message = read_error(path)
    assert message.startswith("rec.csv: ")
    assert_names(message, needles)


@pytest.mark.parametrize(
    ("body", "needles"),
    [
        p
        for p in BAD_TABLES
        if p.id not in {"missing-F", "missing-t-and-F", "one-row", "header-only", "ragged"}
    ],
)
def test_invalid_parquet_table_raises_the_same_error(tmp_path, body, needles):
    """The checks are on the table, whatever its file type."""
    frame = pd.read_csv(write_file(tmp_path / "src.csv", body))
    frame.to_parquet(tmp_path / "rec.parquet", index=False)
    message = read_error(tmp_path / "rec.parquet")
    assert message.startswith("rec.parquet: ")
    assert_names(message, needles)


@pytest.mark.parametrize(
    ("body", "value"),
    [
        pytest.param(
            csv("t,q,F", "0.0,0.1,5.0", "1.25,0.2,5.1", "1.25,0.3,5.2"), "1.25", id="time"
        ),
        pytest.param(csv("t,q,F,pose", "0.0,0.1,5.0,0", "0.001,0.2,5.1,2.5"), "2.5", id="pose"),
    ],
)
def test_messages_quote_values_as_the_user_wrote_them(tmp_path, body, value):
    """Messages are for users: a value reads ``1.25``, not numpy's ``np.float64(1.25)``."""
    message = read_error(write_file(tmp_path / "rec.csv", body))
    assert value in message
    assert "np.float64" not in message, message


def test_duplicated_columns_are_refused():
    frame = pd.DataFrame(
        [[0.0, 0.1, 5.0, 5.0], [0.001, 0.2, 5.1, 5.1]], columns=["t", "q", "F", "F "]
    )
    with pytest.raises(RecordingError, match=r"duplicated column\(s\) \['F'\]"):
        validate_recording(frame, name="mem")


def test_extra_columns_pass_through(tmp_path):
    body = csv(
        "t,q,F,law,target",
        "0.0,0.1,5.0,transparent,",
        "0.001,0.2,5.1,gravity,0.25",
        "0.002,0.3,5.2,gravity,",
    )
    rec = read_recording(write_file(tmp_path / "extra.csv", body))
    assert list(rec.data.columns) == ["t", "q", "F", "law", "target"]
    assert rec.data["law"].tolist() == ["transparent", "gravity", "gravity"]
    target = rec.data["target"].to_numpy(dtype=float)
    assert np.isnan(target[0])
    assert target[1] == 0.25
    assert np.isnan(target[2])
    assert_bit_equal([5.0, 5.1, 5.2], rec.data["F"])


def test_extra_columns_survive_a_parquet_round_trip(tmp_path):
    frame = pd.DataFrame(
        {
            "t": [0.0, 0.001, 0.002],
            "q": [0.1, 0.2, 0.3],
            "F": [5.0, 5.1, 5.2],
            "law": ["transparent", "gravity", "gravity"],
            "target": [np.nan, 0.25, np.nan],
        }
    )
    rec = read_recording(write_recording(frame, tmp_path / "extra.parquet"))
    assert rec.data["law"].tolist() == ["transparent", "gravity", "gravity"]
    assert np.isnan(rec.data["target"].to_numpy(dtype=float)[[0, 2]]).all()


def test_write_validates_a_dataframe_and_writes_nothing_when_invalid(tmp_path):
    frame = pd.DataFrame({"t": [0.0, 0.001, 0.002], "q": [0.1, 0.2, np.nan], "F": [5.0, 5.1, 5.2]})
    with pytest.raises(RecordingError, match=r"column 'q'.*NaN.*row 2"):
        write_recording(frame, tmp_path / "bad.csv", meta=META)
    assert listing(tmp_path) == []


def test_write_refuses_an_unknown_suffix(tmp_path, table):
    with pytest.raises(RecordingError, match=r"\.csv or \.parquet, not '\.xlsx'"):
        write_recording(table, tmp_path / "rec.xlsx")
    assert listing(tmp_path) == []


# ------------------------------------------------------------------------------- sidecar

GOOD_BODY = csv("t,q,F", "0.0,0.1,5.0", "0.001,0.2,5.1", "0.002,0.3,5.2", "0.003,0.4,5.3")


@pytest.mark.parametrize(
    ("sidecar", "prefix", "needles"),
    [
        pytest.param("{not json", "rec.json", ["not valid JSON"], id="not-json"),
        pytest.param("", "rec.json", ["not valid JSON"], id="empty"),
        pytest.param("[1000]", "rec.json", ["must be a JSON object"], id="list"),
        pytest.param(
            '{"sample_rate_hz": -1000}',
            "rec.json",
            ["'sample_rate_hz' must be a positive number", "-1000"],
            id="rate-negative",
        ),
        pytest.param(
            '{"sample_rate_hz": 0}', "rec.json", ["'sample_rate_hz'", "positive"], id="rate-zero"
        ),
        pytest.param(
            '{"sample_rate_hz": "1 kHz"}',
            "rec.json",
            ["'sample_rate_hz' must be a positive number", "'1 kHz'"],
            id="rate-text",
        ),
        pytest.param(
            '{"sample_rate_hz": true}',
            "rec.json",
            ["'sample_rate_hz'", "got True"],
            id="rate-boolean",
        ),
        pytest.param(
            '{"l_m": -0.3}', "rec.json", ["'l_m' must be a positive number", "-0.3"], id="l-neg"
        ),
        pytest.param('{"l_m": "30 cm"}', "rec.json", ["'l_m'", "'30 cm'"], id="l-text"),
        pytest.param('{"l_m": 300}', "rec.json", ["'l_m'", "metres"], id="l-in-mm"),
        pytest.param(
            '{"sample_rate_hz": 100}',
            "rec.csv",
            ["sample_rate_hz = 100", "median rate of 1000 Hz"],
            id="rate-contradicts-time",
        ),
    ],
)
def test_invalid_sidecar_raises_recording_error(tmp_path, sidecar, prefix, needles):
    path = write_file(tmp_path / "rec.csv", GOOD_BODY)
    write_file(tmp_path / "rec.json", sidecar)
    message = read_error(path)
    assert message.startswith(f"{prefix}: ")
    assert_names(message, needles)


def test_time_in_milliseconds_contradicts_the_sidecar_rate(tmp_path):
    path = write_file(tmp_path / "ms.csv", csv("t,q,F", "0,0.1,5.0", "1,0.2,5.1", "2,0.3,5.2"))
    write_file(tmp_path / "ms.json", '{"sample_rate_hz": 1000}')
    assert_names(read_error(path), ["sample_rate_hz = 1000", "median rate of 1 Hz", "seconds"])


def test_sidecar_rate_within_tolerance_is_accepted(tmp_path):
    path = write_file(tmp_path / "rec.csv", GOOD_BODY)
    write_file(tmp_path / "rec.json", '{"sample_rate_hz": 1020, "l_m": 0.25, "site": "lab 2"}')
    meta = read_recording(path).meta
    assert meta == RecordingMeta(sample_rate_hz=1020.0, l_m=0.25, extra={"site": "lab 2"})


# ------------------------------------------------------------------------------ protocol

EFFICACY = Protocol(
    "efficacy",
    poses=("P1", "P2"),
    conditions=("passive", "active", "average"),
    emg_file="eff_emg.parquet",
    emg_rate_hz=1500.0,
)
# EFFICACY in the sidecar.
EFFICACY_JSON = {
    "name": "efficacy",
    "poses": ["P1", "P2"],
    "conditions": ["passive", "active", "average"],
    "emg_file": "eff_emg.parquet",
    "emg_rate_hz": 1500.0,
}


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_protocol_round_trip(tmp_path, suffix):
    meta = RecordingMeta(subject="P01", protocol=EFFICACY, extra={"truth": {"m_eq_kg": 1.9}})
    path = write_recording(pd.read_csv(io.StringIO(GOOD_BODY)), tmp_path / f"r{suffix}", meta=meta)
    side = json.loads(sidecar_path(path).read_text())
    assert side == {"subject": "P01", "protocol": EFFICACY_JSON, "truth": {"m_eq_kg": 1.9}}
    rec = read_recording(path)
    assert rec.meta == meta
    assert rec.meta.protocol.poses == ("P1", "P2")
    assert Protocol.from_dict(EFFICACY.to_dict()) == EFFICACY
    assert Protocol("block").to_dict() == {"name": "block"}  # unset fields are omitted


def test_an_old_sidecar_is_read_into_the_protocol(tmp_path):
    # As armweight wrote sidecars before the protocol object: facts as top-level keys.
    path = write_file(tmp_path / "rec.csv", GOOD_BODY)
    facts = {k: v for k, v in EFFICACY_JSON.items() if k != "name"}
    old = {"subject": "P01", "protocol": "efficacy", **facts, "truth": {"m_eq_kg": 1.9}}
    write_file(tmp_path / "rec.json", json.dumps(old))
    meta = read_recording(path).meta
    assert meta.protocol == EFFICACY
    assert meta.extra == {"truth": {"m_eq_kg": 1.9}}
    write_file(
        tmp_path / "rec.json", '{"protocol": "workspace", "height": "chest", "condition": 3}'
    )
    meta = read_recording(path).meta
    assert meta.protocol == Protocol("workspace", height="chest", condition="3")
    assert meta.extra == {}
    # Without a protocol, the same keys are no protocol's facts: they stay as they were.
    write_file(tmp_path / "rec.json", '{"poses": ["P1"]}')
    meta = read_recording(path).meta
    assert meta.protocol is None and meta.extra == {"poses": ["P1"]}


@pytest.mark.parametrize(
    "protocol",
    ['"treadmill"', '{"name": "treadmill"}', '{"law": "ffcm"}', '{"name": "block", "speed": 1}'],
)
def test_a_bad_protocol_is_one_line_naming_what_is_allowed(tmp_path, protocol):
    path = write_file(tmp_path / "rec.csv", GOOD_BODY)
    write_file(tmp_path / "rec.json", f'{{"protocol": {protocol}}}')
    message = read_error(path)
    assert message.startswith("rec.json: ") and "\n" not in message
    if "treadmill" in protocol:
        assert_names(message, ["unknown protocol 'treadmill'", "calibration", "workspace"])
    elif "speed" in protocol:
        assert_names(message, ["speed", "emg_rate_hz"])
    else:
        assert_names(message, ["name"])
    with pytest.raises(ArmweightError, match=r"^unknown protocol 'treadmill'; the known protocols"):
        Protocol("treadmill")


# ------------------------------------------------------------------------ unreadable files


def test_empty_file(tmp_path):
    assert_names(read_error(write_file(tmp_path / "rec.csv", b"")), ["rec.csv: ", "empty"])


@pytest.mark.parametrize("name", ["rec.txt", "rec.xlsx", "rec"])
def test_unknown_extension(tmp_path, name):
    path = write_file(tmp_path / name, GOOD_BODY)
    suffix = pathlib.Path(name).suffix
    assert_names(read_error(path), [f"{name}: ", f"unknown file type '{suffix}'", ".csv"])


@pytest.mark.parametrize("name", ["absent.csv", "absent.parquet"])
def test_missing_file(tmp_path, name):
    assert_names(read_error(tmp_path / name), [f"{name}: ", "no such file"])


@pytest.mark.parametrize("name", ["session", "looks_like.csv"])
def test_folder_is_not_a_recording(tmp_path, name):
    (tmp_path / name).mkdir()
    assert_names(read_error(tmp_path / name), [f"{name}: ", "is a folder"])


@pytest.mark.parametrize("suffix", [".parquet", ".pq"])
def test_corrupt_parquet_random_bytes(tmp_path, suffix):
    garbage = np.random.default_rng(7).integers(0, 256, 4096, dtype=np.uint8).tobytes()
    path = write_file(tmp_path / f"rec{suffix}", garbage)
    assert_names(read_error(path), [f"rec{suffix}: ", "cannot be read as Parquet"])


def test_truncated_parquet(tmp_path, table):
    whole = write_recording(table, tmp_path / "whole.parquet").read_bytes()
    path = write_file(tmp_path / "cut.parquet", whole[: len(whole) // 2])
    assert_names(read_error(path), ["cut.parquet: ", "cannot be read as Parquet"])


@pytest.mark.parametrize(
    "garbage",
    [
        pytest.param(
            np.random.default_rng(11).integers(0, 256, 4096, dtype=np.uint8).tobytes(), id="random"
        ),
        pytest.param(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xd8\xff\xe0", id="png-header"),
    ],
)
def test_csv_with_binary_garbage(tmp_path, garbage):
    path = write_file(tmp_path / "rec.csv", garbage)
    assert_names(read_error(path), ["rec.csv: ", "cannot be read as CSV"])


def test_parquet_renamed_to_csv(tmp_path, table):
    parquet = write_recording(table, tmp_path / "real.parquet")
    path = write_file(tmp_path / "fake.csv", parquet.read_bytes())
    assert_names(read_error(path), ["fake.csv: ", "cannot be read as CSV"])


# ------------------------------------------------------------------------- atomic writing


def _write_partially_then_fail(exc: BaseException, partial: bytes):
    def fake_writer(self, path, *args, **kwargs):
        pathlib.Path(path).write_bytes(partial)
        raise exc

    return fake_writer


@pytest.mark.parametrize(
    ("suffix", "method", "partial"),
    [(".csv", "to_csv", b"t,q,F\n0.0,0.1,"), (".parquet", "to_parquet", b"PAR1\x15\x04")],
)
@pytest.mark.parametrize("exc", [OSError(28, "No space left on device"), KeyboardInterrupt()])
def test_failed_write_leaves_no_file(tmp_path, monkeypatch, table, suffix, method, partial, exc):
    monkeypatch.setattr(pd.DataFrame, method, _write_partially_then_fail(exc, partial))
    # A disk error becomes a one-line user error; an interrupt stays an interrupt.
    expected = ArmweightError if isinstance(exc, OSError) else type(exc)
    with pytest.raises(expected):
        write_recording(table, tmp_path / f"rec{suffix}", meta=META)
    assert listing(tmp_path) == []


@pytest.mark.parametrize(
    ("suffix", "method", "partial"),
    [(".csv", "to_csv", b"t,q,F\n0.0,0.1,"), (".parquet", "to_parquet", b"PAR1\x15\x04")],
)
def test_failed_write_keeps_the_previous_version(
    tmp_path, monkeypatch, table, suffix, method, partial
):
    path = write_recording(table, tmp_path / f"rec{suffix}", meta=META)
    before = {name: (tmp_path / name).read_bytes() for name in listing(tmp_path)}
    assert sorted(before) == sorted([f"rec{suffix}", "rec.json"])

    changed = table.assign(F=table["F"] + 1.0)
    new_meta = RecordingMeta(sample_rate_hz=1000.0, subject="P02")
    monkeypatch.setattr(pd.DataFrame, method, _write_partially_then_fail(OSError("boom"), partial))
    with pytest.raises(ArmweightError, match="boom"):
        write_recording(changed, path, meta=new_meta)

    assert {name: (tmp_path / name).read_bytes() for name in listing(tmp_path)} == before
    monkeypatch.undo()
    assert_bit_equal(table["F"], read_recording(path).data["F"])


def test_write_into_a_missing_folder_is_an_armweight_error(tmp_path, table):
    with pytest.raises(ArmweightError, match="does not exist"):
        write_recording(table, tmp_path / "missing" / "rec.csv")
    assert listing(tmp_path) == []


def test_a_writer_killed_midway_leaves_a_temporary_file_the_next_write_removes(tmp_path):
    # Issue 31: SIGKILL during synth-calibration left `.big.csv.<random>~.csv` (24-59 MB) that
    # no later run removed. The temporary file names its process; the next write of the same
    # destination removes those of processes that are gone, and keeps a live one's.
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "big.csv"
    writer = subprocess.Popen([sys.executable, "-m", "armweight.cli", "synth-calibration",
                               str(out), "--poses", "400", "--hold", "20"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.monotonic() + 120
    while not (left := [p for p in tmp_path.iterdir() if p.name.startswith(".big.csv.")]):
        assert writer.poll() is None and time.monotonic() < deadline, "no temporary file seen"
        time.sleep(0.01)
    writer.send_signal(signal.SIGKILL)
    writer.wait()
    assert not out.exists() and [p.exists() for p in left] == [True]
    assert left[0].name.startswith(f".big.csv.armweight-{writer.pid}-")
    # A live process's temporary file (this one's) is not touched.
    mine = tmp_path / f".big.csv.armweight-{os.getpid()}-x~.csv"
    mine.write_text("in progress")
    write_recording(synthetic_calibration(n_poses=4, hold_s=1.0, seed=0).data, out)
    assert not left[0].exists() and mine.exists()
    assert read_recording(out).data.shape[0] > 0


# ------------------------------------------------------------------------ parameter files


def _params(**extra) -> dict:
    return {
        "schema_version": SCHEMA_VERSION,
        "kind": "sagittal_weight",
        "m_eq_kg": 1.93,
        "phi_rad": 0.21,
        "provenance": {"input_sha256": "0" * 64},
        **extra,
    }


def test_params_round_trip(tmp_path):
    path = tmp_path / "params.json"
    assert write_params(path, _params()) == path
    assert read_params(path, kind="sagittal_weight") == _params()
    assert read_params(path) == _params()
    assert listing(tmp_path) == ["params.json"]


def _read_params_error(path, **kwargs) -> str:
    with pytest.raises(ArmweightError) as info:
        read_params(path, **kwargs)
    return str(info.value)


def test_params_of_another_kind(tmp_path):
    path = write_params(tmp_path / "robot.json", _params(kind="robot_model"))
    message = _read_params_error(path, kind="sagittal_weight")
    assert_names(message, ["robot.json: ", "'robot_model'", "expected 'sagittal_weight'"])


@pytest.mark.parametrize("version", [SCHEMA_VERSION + 1, 99, "1", None])
def test_params_with_unreadable_schema_version(tmp_path, version):
    path = write_params(tmp_path / "future.json", _params(schema_version=version))
    message = _read_params_error(path, kind="sagittal_weight")
    assert_names(message, ["future.json: ", f"schema_version {version!r}", "upgrade"])


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        pytest.param("{m_eq_kg: 1.93", "not a valid JSON", id="broken"),
        pytest.param("", "not a valid JSON", id="empty"),
        pytest.param("[1.93, 0.21]", "no 'kind' field", id="list"),
        pytest.param('{"m_eq_kg": 1.93}', "no 'kind' field", id="no-kind"),
    ],
)
def test_params_that_are_not_a_parameter_file(tmp_path, text, needle):
    path = write_file(tmp_path / "p.json", text)
    assert_names(_read_params_error(path), ["p.json: ", needle])


def test_missing_params_file(tmp_path):
    assert_names(
        _read_params_error(tmp_path / "none.json"), ["none.json", "no such parameter file"]
    )


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_params_are_refused_and_leave_no_file(tmp_path, bad):
    with pytest.raises(ArmweightError, match="NaN or inf"):
        write_params(tmp_path / "params.json", _params(m_eq_kg=bad))
    assert listing(tmp_path) == []


def test_nan_params_keep_the_previous_file(tmp_path):
    path = write_params(tmp_path / "params.json", _params())
    before = path.read_bytes()
    with pytest.raises(ArmweightError, match="NaN or inf"):
        write_params(path, _params(ci95={"m_eq_kg": [math.nan, 2.0]}))
    assert path.read_bytes() == before
    assert listing(tmp_path) == ["params.json"]


def test_failed_params_write_keeps_the_previous_file(tmp_path, monkeypatch):
    path = write_params(tmp_path / "params.json", _params())
    before = path.read_bytes()
    real_write_text = pathlib.Path.write_text

    def half_then_fail(self, text, *args, **kwargs):
        real_write_text(self, text[: len(text) // 2], *args, **kwargs)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pathlib.Path, "write_text", half_then_fail)
    with pytest.raises(ArmweightError, match="No space left"):
        write_params(path, _params(m_eq_kg=2.5))
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert listing(tmp_path) == ["params.json"]


def test_params_without_common_fields_are_refused(tmp_path):
    incomplete = _params()
    del incomplete["provenance"]
    with pytest.raises(ArmweightError, match=r"lacks \['provenance'\]"):
        write_params(tmp_path / "params.json", incomplete)
    assert listing(tmp_path) == []


# ------------------------------------------------------------ hostile files (issue 14)
# A file must be refused in bounded memory and in one short line: the scan before pandas
# refuses NUL bytes, non-UTF-8 text and absurd lines, so pandas never sees them.


@pytest.fixture
def pandas_must_not_read(monkeypatch):
    """Make ``pandas.read_csv`` fail loudly: the refusal must come before pandas reads."""

    def refuse(*args, **kwargs):
        raise AssertionError("pandas.read_csv was called on a file the scan should refuse")

    monkeypatch.setattr(pd, "read_csv", refuse)


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        pytest.param(b"\0" * (4 << 20), "NUL bytes (byte 0)", id="nul-4MB"),
        pytest.param(b"t,q,F\n0,0,1\n" + b"\0" * (3 << 20), "NUL bytes (byte 12)", id="nul-tail"),
        pytest.param(b"t,q,F\n" + b"7" * (3 << 20) + b"\n", "a line is over", id="long-line"),
        pytest.param(b"t" * (2 << 20), "a line is over", id="long-header"),
        pytest.param("t,q,F,café\n0,0,1,2\n".encode("latin-1"), "not UTF-8", id="latin-1"),
    ],
)
def test_hostile_csv_is_refused_before_pandas_in_one_short_line(
    tmp_path, pandas_must_not_read, content, needle
):
    message = read_error(write_file(tmp_path / "disk.csv", content))
    assert_names(message, ["disk.csv: ", "cannot be read as CSV", needle])
    assert len(message) < 160 and "\n" not in message, message


def test_parquet_numbers_stored_as_text_are_refused(tmp_path, table):
    frame = table.drop(columns=["pose"], errors="ignore").assign(F=table["F"].astype(str))
    path = tmp_path / "text.parquet"
    frame.to_parquet(path, index=False)
    message = read_error(path)
    assert_names(message, ["text.parquet: ", "column 'F'", "stored as text", "float64"])
    assert len(message) < 160, message


def test_european_export_is_read_with_a_note(tmp_path):
    from armweight.io import RecordingNote

    body = "t;q;F;law\n0,000;0,10;5,25;jm\n0,001;-0,20;5,5;jm\n0,002;1,5e-1;6;jm\n"
    path = write_file(tmp_path / "eu.csv", body)
    with pytest.warns(RecordingNote, match=r"eu\.csv: read as a ';'-separated .*decimal commas"):
        recording = read_recording(path)
    assert recording.t.tolist() == [0.0, 0.001, 0.002]
    assert recording.q.tolist() == [0.1, -0.2, 0.15]
    assert recording.F.tolist() == [5.25, 5.5, 6.0]
    assert recording.data["law"].tolist() == ["jm"] * 3


def test_semicolon_export_with_decimal_points_is_read(tmp_path):
    from armweight.io import RecordingNote

    path = write_file(tmp_path / "semi.csv", "t;q;F\n0.0;0.1;5.25\n0.001;0.2;5.5\n")
    with pytest.warns(RecordingNote, match=r"';'-separated table \("):
        recording = read_recording(path)
    assert recording.F.tolist() == [5.25, 5.5]


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_exactly_duplicated_columns_in_a_file_are_refused(tmp_path, suffix):
    # pandas reads a CSV header t,q,F,F as t,q,F,F.1 and a reader would use the first F without
    # a word (issue 31); a Parquet file can hold two columns of one name too.
    path = tmp_path / f"rec{suffix}"
    if suffix == ".csv":
        path.write_text("t,q,F,F\n0,0,1,2\n0.001,0,1,2\n")
    else:
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.table([pa.array([0.0, 0.001]), pa.array([0.0, 0.0]), pa.array([1.0, 1.0]),
                          pa.array([2.0, 2.0])], names=["t", "q", "F", "F"])  # fmt: skip
        pq.write_table(table, path)
    with pytest.raises(RecordingError, match=r"duplicated column\(s\) \['F'\]"):
        read_recording(path)
