"""Hostile and odd inputs across every subcommand: each ends in one short line, exit code 2.

Each case gives the argv (``{d}`` is the case's folder), the tiny files it creates there, the
exit code and a part of the message. Every case checks: the code, exactly one line on stderr,
no traceback, at most 300 characters, and no file left beyond the inputs. ``docs/hostile-
inputs.md`` is generated from this table: ``python tests/test_hostile_inputs.py`` rewrites it,
and a test checks that it lists every case.
"""

import io
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from armweight.cli import main

DOC = Path(__file__).resolve().parents[1] / "docs" / "hostile-inputs.md"
TINY = "t,q,F\n0,0.1,5\n0.001,0.2,5.1\n0.002,0.3,5.2\n"
NOT_XML = "this is not xml\n"
# j3 makes the root a child: no root link, urdfdom's "not a valid tree".
LOOP_URDF = (
    '<robot name="loop"><link name="base"/><link name="a"/><link name="b"/>'
    '<joint name="j1" type="fixed"><parent link="base"/><child link="a"/></joint>'
    '<joint name="j2" type="fixed"><parent link="a"/><child link="b"/></joint>'
    '<joint name="j3" type="fixed"><parent link="b"/><child link="base"/></joint></robot>'
)
CALIBRATION_SIDECAR = '{"protocol": "calibration", "subject": "P01"}'

BARE_URDF = (
    '<robot name="bare"><link name="base"/><link name="arm"/><joint name="j1" type="revolute">'
    '<parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>'
    '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
)


def _parquet(**columns) -> bytes:
    buffer = io.BytesIO()
    pd.DataFrame(columns).to_parquet(buffer, index=False)
    return buffer.getvalue()


def _robot_run(torque: float) -> str:
    t = np.arange(0.0, 40.0, 5e-3)
    q = -0.4 + 0.9 * np.sin(0.7 * t) + 0.2 * np.sin(2.9 * t)
    return pd.DataFrame({"t": t, "q": q, "tau_motor": torque}).to_csv(index=False)


TEXT_F = _parquet(t=[0.0, 0.001, 0.002], q=[0.1, 0.2, 0.3], F=["5.0", "5.1", "5.2"])
NUL = b"\0" * (1 << 20)


def _edf(start_year: int) -> bytes:
    """A 2-s EDF+ file of one 100 Hz channel, written by pyedflib, starting on 1 Jan of a year."""
    import datetime
    import tempfile

    import pyedflib

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "x.edf"
        writer = pyedflib.EdfWriter(str(path), 1, file_type=pyedflib.FILETYPE_EDFPLUS)
        writer.setSignalHeaders(
            [
                {
                    "label": "EMG1",
                    "dimension": "uV",
                    "sample_frequency": 100,
                    "physical_max": 100,
                    "physical_min": -100,
                    "digital_max": 32767,
                    "digital_min": -32768,
                }
            ]
        )
        writer.setStartdatetime(datetime.datetime(start_year, 1, 1))
        writer.writeSamples([np.zeros(200)])
        writer.close()
        return path.read_bytes()


DELSYS = "X[s],EMG 1 (mV),X[s],Force (N)\n0,1,0,5\n0.0005,2,0.0005,5\n0.001,3,0.001,5\n"


def _robot_json() -> str:
    from armweight.sim.able import AbleRobot
    from armweight.sim.protocols import nominal_compensation

    return json.dumps({"schema_version": 1, "kind": "robot_dynamics", "provenance": {},
                       **nominal_compensation(AbleRobot()).to_dict()})  # fmt: skip


#: A robot_dynamics file: the ABLE-like robot's design values.
ROBOT_JSON = _robot_json()
HEAVY = "subject,model,m_eq_kg,m_eq_ci95_low_kg,m_eq_ci95_high_kg,phi_rad,phi_ci95_low_rad,"
HEAVY += "phi_ci95_high_rad,mae_N,n_poses,recording\nP1,jm,heavy,1,2,0.2,0.1,0.3,0.4,8,c.csv\n"

# (id, argv, files {name: content}, exit code, part of the message)
CASES = [
    # identify
    ("nul-bytes", ["identify", "{d}/c.csv"], {"c.csv": NUL}, 2, "NUL bytes (byte 0)"),
    ("empty-file", ["identify", "{d}/c.csv"], {"c.csv": ""}, 2, "the file is empty"),
    ("no-file", ["identify", "{d}/none.csv"], {}, 2, "no such file"),
    ("folder", ["identify", "{d}/sub.csv"], {"sub.csv/x": ""}, 2, "is a folder"),
    ("txt-suffix", ["identify", "{d}/c.txt"], {"c.txt": TINY}, 2, "unknown file type '.txt'"),
    (
        "latin-1",
        ["identify", "{d}/c.csv"],
        {"c.csv": "t,q,F,café\n".encode("latin-1")},
        2,
        "not UTF-8",
    ),
    (
        "long-line",
        ["identify", "{d}/c.csv"],
        {"c.csv": "t,q,F\n" + "7" * 100_000},
        2,
        "a line is over 65536 bytes",
    ),
    ("header-only", ["identify", "{d}/c.csv"], {"c.csv": "t,q,F\n"}, 2, "0 data row(s)"),
    (
        "no-columns",
        ["identify", "{d}/c.csv"],
        {"c.csv": "a,b\n1,2\n3,4\n"},
        2,
        "missing required column(s) ['t', 'q', 'F']",
    ),
    (
        "unit-in-cell",
        ["identify", "{d}/c.csv"],
        {"c.csv": "t,q,F\n0,0,5.2 N\n0.001,0,1\n"},
        2,
        "column 'F' is not numeric (row 0: '5.2 N')",
    ),
    (
        "empty-cell",
        ["identify", "{d}/c.csv"],
        {"c.csv": "t,q,F\n0,0,\n0.001,0,1\n"},
        2,
        "non-finite value(s)",
    ),
    (
        "inf-cell",
        ["identify", "{d}/c.csv"],
        {"c.csv": "t,q,F\n0,0,inf\n0.001,0,1\n"},
        2,
        "first inf at row 0",
    ),
    (
        "time-backwards",
        ["identify", "{d}/c.csv"],
        {"c.csv": "t,q,F\n1,0,1\n0,0,1\n"},
        2,
        "not strictly increasing",
    ),
    (
        "degrees",
        ["identify", "{d}/c.csv"],
        {"c.csv": "t,q,F\n0,90,1\n0.001,91,1\n"},
        2,
        "looks like degrees",
    ),
    (
        "dates",
        ["identify", "{d}/c.csv"],
        {"c.csv": "t,q,F\n2024-01-01,0,1\n2024-01-02,0,1\n"},
        2,
        "column 't' is not numeric",
    ),
    (
        "duplicate-column",
        ["identify", "{d}/c.csv"],
        {"c.csv": "t,q,F,F \n0,0,1,1\n1,0,1,1\n"},
        2,
        "duplicated column(s) ['F']",
    ),
    (
        "pose-fraction",
        ["identify", "{d}/c.csv"],
        {"c.csv": "t,q,F,pose\n0,0,1,0.5\n0.001,0,1,0\n"},
        2,
        "column 'pose' must hold integers",
    ),
    (
        "sidecar-not-json",
        ["identify", "{d}/c.csv"],
        {"c.csv": TINY, "c.json": "{"},
        2,
        "the sidecar is not valid JSON",
    ),
    (
        "sidecar-list",
        ["identify", "{d}/c.csv"],
        {"c.csv": TINY, "c.json": "[1000]"},
        2,
        "must be a JSON object",
    ),
    (
        "sidecar-rate",
        ["identify", "{d}/c.csv"],
        {"c.csv": TINY, "c.json": '{"sample_rate_hz": -1}'},
        2,
        "'sample_rate_hz' must be a positive",
    ),
    (
        "sidecar-lever-mm",
        ["identify", "{d}/c.csv"],
        {"c.csv": TINY, "c.json": '{"l_m": 180}'},
        2,
        "is not a lever arm",
    ),
    (
        "parquet-text",
        ["identify", "{d}/c.parquet"],
        {"c.parquet": TEXT_F},
        2,
        "column 'F' holds numbers stored as text",
    ),
    (
        "parquet-corrupt",
        ["identify", "{d}/c.parquet"],
        {"c.parquet": b"PAR1 garbage"},
        2,
        "cannot be read as Parquet",
    ),
    ("parquet-as-csv", ["identify", "{d}/c.csv"], {"c.csv": TEXT_F}, 2, "cannot be read as CSV"),
    ("too-few-holds", ["identify", "{d}/c.csv"], {"c.csv": TINY}, 2, "found 0 hold(s)"),
    (
        "out-no-folder",
        ["identify", "{d}/c.csv", "--out", "{d}/no/p.json"],
        {"c.csv": TINY},
        2,
        "does not exist",
    ),
    (
        "out-suffix",
        ["identify", "{d}/c.csv", "--out", "{d}/p.txt"],
        {"c.csv": TINY},
        2,
        "must end in .json",
    ),
    (
        "out-is-input",
        ["identify", "{d}/c.csv", "--out", "{d}/c.json"],
        {"c.csv": TINY},
        2,
        "would overwrite the input",
    ),
    (
        "out-other-json",
        ["identify", "{d}/c.csv", "--out", "{d}/x.json"],
        {"c.csv": TINY, "x.json": "{}"},
        2,
        "is not a 'sagittal_weight' file",
    ),
    (
        "min-hold-negative",
        ["identify", "{d}/c.csv", "--min-hold", "-1"],
        {},
        2,
        "expected a positive number",
    ),
    ("model-choice", ["identify", "{d}/c.csv", "--model", "mj"], {}, 2, "invalid choice: 'mj'"),
    (
        "semicolon-bad",
        ["identify", "{d}/c.csv"],
        {"c.csv": "t;q;F\n0,0;0,1;x\n0,1;0;1\n"},
        2,
        "column 'F' is not numeric",
    ),
    # identify-robot
    (
        "robot-no-torque-col",
        ["identify-robot", "{d}/r.csv"],
        {"r.csv": TINY},
        2,
        "missing required column(s) ['tau_motor']",
    ),
    (
        "robot-with-user",
        ["identify-robot", "{d}/r.csv"],
        {"r.csv": "t,q,tau_motor,F\n0,0,1,1\n1,0,1,1\n"},
        2,
        "has a user attached",
    ),
    (
        "robot-too-short",
        ["identify-robot", "{d}/r.csv"],
        {"r.csv": "t,q,tau_motor\n0,0,1\n0.001,0.1,1\n0.002,0.2,1\n"},
        2,
        "too short",
    ),
    (
        "robot-zero-torque",
        ["identify-robot", "{d}/r.csv", "--out", "{d}/robot.json"],
        {"r.csv": _robot_run(0.0)},
        2,
        "motor torque is constant (0 N·m",
    ),
    (
        "robot-cutoff-zero",
        ["identify-robot", "{d}/r.csv", "--cutoff", "0"],
        {},
        2,
        "expected a positive number",
    ),
    ("robot-nul", ["identify-robot", "{d}/r.csv"], {"r.csv": NUL}, 2, "NUL bytes"),
    # learn-ff
    (
        "ff-twice",
        ["learn-ff", "{d}/b.csv", "{d}/b.csv", "--stage", "fftf", "--out", "{d}/f.json"],
        {"b.csv": TINY},
        2,
        "b.csv given twice",
    ),
    (
        "ff-same-content",
        ["learn-ff", "{d}/b.csv", "{d}/c.csv", "--stage", "fftf", "--out", "{d}/f.json"],
        {"b.csv": TINY, "c.csv": TINY},
        2,
        "c.csv has the same content as b.csv",
    ),
    (
        "ff-ffcm-alone",
        ["learn-ff", "{d}/b.csv", "--stage", "ffcm", "--out", "{d}/f.json"],
        {"b.csv": TINY},
        2,
        "needs --fftf",
    ),
    (
        "ff-not-a-block",
        ["learn-ff", "{d}/b.csv", "--stage", "fftf", "--out", "{d}/f.json"],
        {"b.csv": TINY},
        2,
        "a block needs the columns",
    ),
    (
        "ff-out-suffix",
        ["learn-ff", "{d}/b.csv", "--stage", "fftf", "--out", "{d}/f.txt"],
        {"b.csv": TINY},
        2,
        "must end in .json",
    ),
    (
        "ff-nul",
        ["learn-ff", "{d}/b.csv", "--stage", "fftf", "--out", "{d}/f.json"],
        {"b.csv": NUL},
        2,
        "NUL bytes",
    ),
    (
        "ff-parquet-text",
        ["learn-ff", "{d}/b.parquet", "--stage", "fftf", "--out", "{d}/f.json"],
        {"b.parquet": TEXT_F},
        2,
        "stored as text",
    ),
    (
        "ff-stage-choice",
        ["learn-ff", "{d}/b.csv", "--stage", "ff", "--out", "{d}/f.json"],
        {},
        2,
        "invalid choice: 'ff'",
    ),
    # identify-arm
    (
        "arm-sagittal-file",
        ["identify-arm", "{d}/a.csv", "--method", "full"],
        {"a.csv": TINY},
        2,
        "a multi-DoF calibration has q_<joint>",
    ),
    (
        "arm-urdf-not-xml",
        ["identify-arm", "{d}/a.csv", "--method", "full", "--robot", "{d}/r.urdf"],
        {"a.csv": TINY, "r.urdf": NOT_XML},
        2,
        "not XML",
    ),
    (
        "arm-urdf-missing",
        ["identify-arm", "{d}/a.csv", "--method", "full", "--robot", "{d}/none.urdf"],
        {"a.csv": TINY},
        2,
        "no such URDF file",
    ),
    (
        # Issue 31: urdfdom's own three lines came on stderr before armweight's one.
        "arm-urdf-loop",
        ["identify-arm", "{d}/a.csv", "--method", "full", "--robot", "{d}/r.urdf"],
        {"a.csv": TINY, "r.urdf": LOOP_URDF},
        2,
        "not a valid tree",
    ),
    (
        "arm-urdf-frames",
        ["identify-arm", "{d}/a.csv", "--method", "full", "--robot", "{d}/r.urdf"],
        {"a.csv": TINY, "r.urdf": BARE_URDF},
        2,
        "pass --device",
    ),
    (
        "arm-device-missing",
        ["identify-arm", "{d}/a.csv", "--method", "full", "--device", "{d}/none.toml"],
        {"a.csv": TINY},
        2,
        "no such device file",
    ),
    (
        "arm-device-not-toml",
        ["identify-arm", "{d}/a.csv", "--method", "full", "--device", "{d}/d.toml"],
        {"a.csv": TINY, "d.toml": "[cuffs"},
        2,
        "not a valid TOML",
    ),
    (
        "arm-support",
        ["identify-arm", "{d}/a.csv", "--method", "full", "--support-forearm", "1.5"],
        {"a.csv": TINY},
        2,
        "support level must be in [0, 1]",
    ),
    (
        "arm-sex-choice",
        ["identify-arm", "{d}/a.csv", "--method", "average", "--sex", "x"],
        {},
        2,
        "invalid choice: 'x'",
    ),
    ("arm-method-missing", ["identify-arm", "{d}/a.csv"], {}, 2, "--method"),
    (
        "arm-parquet-text",
        ["identify-arm", "{d}/a.parquet", "--method", "full"],
        {"a.parquet": _parquet(t=["0", "1"])},
        2,
        "column 't' holds numbers stored as text",
    ),
    # sensitivity
    (
        "sens-nul",
        ["sensitivity", "{d}/a.csv", "--out", "{d}/s.csv"],
        {"a.csv": NUL},
        2,
        "NUL bytes",
    ),
    ("sens-no-file", ["sensitivity", "{d}/none.csv", "--out", "{d}/s.csv"], {}, 2, "no such file"),
    ("sens-no-out", ["sensitivity", "{d}/a.csv"], {}, 2, "--out"),
    # simulate
    ("sim-protocol", ["simulate", "walk", "--out", "{d}/x.csv"], {}, 2, "invalid choice: 'walk'"),
    (
        "sim-out-folder",
        ["simulate", "calibration", "--out", "{d}/no/x.csv"],
        {},
        2,
        "does not exist",
    ),
    (
        "sim-law",
        ["simulate", "block", "--law", "magic", "--out", "{d}/x.csv"],
        {},
        2,
        "invalid choice: 'magic'",
    ),
    # synth-calibration
    ("synth-suffix", ["synth-calibration", "{d}/c.txt"], {}, 2, "must end in .csv or .parquet"),
    ("synth-out-folder", ["synth-calibration", "{d}/no/c.csv"], {}, 2, "does not exist"),
    ("synth-poses", ["synth-calibration", "{d}/c.csv", "--poses", "x"], {}, 2, "invalid int value"),
    # Issue 31: one pose was written, and identify then refused the file ("need at least 4").
    (
        "synth-one-pose",
        ["synth-calibration", "{d}/c.csv", "--poses", "1"],
        {},
        2,
        "identify needs at least 4 holds",
    ),
    # analyze
    (
        "analyze-empty",
        ["analyze", "{d}/e.csv", "--out", "{d}/res"],
        {"e.csv": ""},
        2,
        "the file is empty",
    ),
    (
        "analyze-twice",
        ["analyze", "{d}/c.csv", "{d}/c.csv", "--out", "{d}/res"],
        {"c.csv": TINY},
        2,
        "is given twice",
    ),
    (
        # Issue 31: a copy under another name listed the subject twice in identification.csv.
        "analyze-copy",
        ["analyze", "{d}/c.csv", "{d}/copy.csv", "--out", "{d}/res"],
        {
            "c.csv": TINY,
            "c.json": CALIBRATION_SIDECAR,
            "copy.csv": TINY,
            "copy.json": CALIBRATION_SIDECAR,
        },
        2,
        "has the same content as",
    ),
    (
        "analyze-out-file",
        ["analyze", "{d}/c.csv", "--out", "{d}/c.csv"],
        {"c.csv": TINY},
        2,
        "is a file",
    ),
    (
        "analyze-min-subjects",
        ["analyze", "{d}/c.csv", "--out", "{d}/res", "--min-subjects", "1"],
        {"c.csv": TINY},
        2,
        "--min-subjects must be at least 2",
    ),
    (
        "analyze-no-protocol",
        ["analyze", "{d}/c.csv", "--out", "{d}/res"],
        {"c.csv": TINY},
        2,
        "names no 'protocol'",
    ),
    # report
    ("report-no-folder", ["report", "{d}/none"], {}, 2, "is not a folder"),
    ("report-empty-folder", ["report", "{d}/res"], {"res/.keep": ""}, 2, "holds no analysis table"),
    (
        "report-heavy",
        ["report", "{d}/res"],
        {"res/identification.csv": HEAVY},
        2,
        "column 'm_eq_kg' holds 'heavy' (row 0), not a number",
    ),
    (
        "report-json",
        ["report", "{d}/res"],
        {"res/identification.csv": HEAVY, "res/analysis.json": "{"},
        2,
        "not valid JSON",
    ),
    # replay
    (
        "replay-no-robot",
        ["replay", "{d}/b.csv", "--law", "bc", "--out", "{d}/o.csv"],
        {},
        2,
        "--robot",
    ),
    (
        "replay-nul",
        [
            "replay",
            "{d}/b.csv",
            "--law",
            "transparent",
            "--robot",
            "{d}/r.json",
            "--out",
            "{d}/o.csv",
        ],
        {"b.csv": NUL, "r.json": "{}"},
        2,
        "r.json: not an armweight parameter file",
    ),
    # session
    ("session-no-subcommand", ["session"], {}, 2, "required: SUBCOMMAND"),
    ("session-unknown", ["session", "go"], {}, 2, "invalid choice: 'go'"),
    (
        "session-run-unknown-protocol",
        ["session", "run", "nonesuch", "--device", "udp://127.0.0.1:9", "--out", "{d}/o.parquet"],
        {},
        2,
        "unknown protocol 'nonesuch'",
    ),
    (
        "session-run-bad-device",
        [
            "session",
            "run",
            "v-calibration",
            "--subject",
            "P01",
            "--device",
            "tcp://x",
            "--out",
            "{d}/o.parquet",
        ],
        {},
        2,
        "give it as udp://HOST:PORT",
    ),
    (
        "session-run-bad-override",
        [
            "session",
            "run",
            "v-calibration",
            "--device",
            "udp://127.0.0.1:9",
            "--set",
            "bogus=1",
            "--out",
            "{d}/o.parquet",
        ],
        {},
        2,
        "unknown override 'bogus'",
    ),
    (
        "session-run-law-missing",
        ["session", "run", "v-block", "--device", "udp://127.0.0.1:9", "--out", "{d}/o.parquet"],
        {},
        2,
        "runs a law: give --law",
    ),
    (
        "session-run-no-device",
        [
            "session",
            "run",
            "v-calibration",
            "--subject",
            "P01",
            "--device",
            "udp://127.0.0.1:9",
            "--out",
            "{d}/o.parquet",
        ],
        {},
        2,
        "no device answered at udp://127.0.0.1:9",
    ),
    (
        "session-run-no-subject",
        [
            "session",
            "run",
            "v-calibration",
            "--device",
            "udp://127.0.0.1:9",
            "--out",
            "{d}/o.parquet",
        ],
        {},
        2,
        "give --subject ID",
    ),
    ("session-recover-nothing", ["session", "recover", "{d}/o.parquet"], {}, 2, "o.parquet"),
    (
        "session-v-stdin-unreadable",
        [
            "session",
            "v",
            "--device",
            "udp://127.0.0.1:9",
            "--participant-id",
            "P01",
            "--l-m",
            "0.16",
            "--robot",
            "{d}/r.json",
            "--out",
            "{d}/s",
        ],
        {"r.json": ROBOT_JSON},
        2,
        "give --yes for a scripted run",
    ),
    (
        "session-v-yes-no-robot",
        [
            "session",
            "v",
            "--device",
            "udp://127.0.0.1:9",
            "--participant-id",
            "P01",
            "--l-m",
            "0.16",
            "--yes",
            "--out",
            "{d}/s",
        ],
        {},
        2,
        "--yes leaves nobody to remove it",
    ),
    (
        "session-j-bad-set",
        [
            "session",
            "j",
            "--device",
            "udp://127.0.0.1:9",
            "--participant-id",
            "P01",
            "--height-m",
            "1.7",
            "--mass-kg",
            "70",
            "--sex",
            "male",
            "--set",
            "hold=2",
            "--out",
            "{d}/s",
        ],
        {},
        2,
        "no step of this session takes hold",
    ),
    # device
    ("device-loss", ["device", "serve", "--loss", "2"], {}, 2, "--loss 2.0: give a fraction"),
    ("device-seed", ["device", "serve", "--participant", "-1"], {}, 2, "a seed is an integer"),
    ("device-port", ["device", "serve", "--port", "70000"], {}, 2, "--port 70000"),
    # study (cheap argument errors only)
    (
        "study-participants",
        ["study", "--out", "{d}/s", "--participants", "abc"],
        {},
        2,
        "invalid int value: 'abc'",
    ),
    ("study-no-out", ["study"], {}, 2, "--out"),
    (
        "study-extra-unknown",
        ["study", "--out", "{d}/s", "--extra", "offset,bogus"],
        {},
        2,
        "unknown condition 'bogus'",
    ),
    # convert
    (
        "convert-unknown-format",
        ["convert", "{d}/x.txt", "--map", "a=emg_a", "--out", "{d}/o.parquet"],
        {"x.txt": TINY},
        2,
        "unknown lab format '.txt'",
    ),
    (
        "convert-csv-neither",
        ["convert", "{d}/x.csv", "--list"],
        {"x.csv": TINY},
        2,
        "neither a Vicon Nexus export",
    ),
    ("convert-no-file", ["convert", "{d}/none.xdf", "--list"], {}, 2, "no such file"),
    (
        "convert-no-map",
        ["convert", "{d}/d.csv", "--out", "{d}/o.parquet"],
        {"d.csv": DELSYS},
        2,
        "give --map SRC=DST",
    ),
    (
        "convert-map-form",
        ["convert", "{d}/d.csv", "--map", "EMG 1", "--out", "{d}/o.parquet"],
        {"d.csv": DELSYS},
        2,
        "give SRC=DST",
    ),
    (
        "convert-map-missing",
        ["convert", "{d}/d.csv", "--map", "EMG9=emg_biceps", "--out", "{d}/o.parquet"],
        {"d.csv": DELSYS},
        2,
        "no channel 'EMG9'",
    ),
    (
        "convert-emg-in-newtons",
        ["convert", "{d}/d.csv", "--map", "Force=emg_biceps", "--out", "{d}/o.parquet"],
        {"d.csv": DELSYS},
        2,
        "emg_biceps is in V",
    ),
    (
        "convert-out-suffix",
        ["convert", "{d}/d.csv", "--map", "EMG 1=emg_b", "--out", "{d}/o.txt"],
        {"d.csv": DELSYS},
        2,
        "must end in .csv or .parquet or .pq",
    ),
    (
        "convert-edf-corrupt",
        ["convert", "{d}/x.edf", "--list"],
        {"x.edf": b"0       garbage"},
        2,
        "cannot be read as EDF/BDF",
    ),
    (
        "convert-c3d-corrupt",
        ["convert", "{d}/x.c3d", "--list"],
        {"x.c3d": b"\x02P" + NUL[:600]},
        2,
        "x.c3d: cannot be read as C3D",
    ),
    (
        "convert-xdf-corrupt",
        ["convert", "{d}/x.xdf", "--list"],
        {"x.xdf": b"XDF:\x01\xff"},
        2,
        "cannot be read as XDF",
    ),
    (
        "convert-vicon-truncated",
        ["convert", "{d}/v.csv", "--list"],
        {"v.csv": "Devices\n2000\n"},
        2,
        "lacks its rate and three header rows",
    ),
    (
        "convert-bag-no-metadata",
        ["convert", "{d}/bag", "--list"],
        {"bag/x.db3": b"SQLite"},
        2,
        "without metadata.yaml",
    ),
    (
        "convert-ambiguous",
        ["convert", "{d}/a.csv", "{d}/b.csv", "--map", "EMG 1=emg_a", "--out", "{d}/o.parquet"],
        {"a.csv": DELSYS, "b.csv": DELSYS},
        2,
        "in several inputs",
    ),
    (
        "convert-no-shared-clock",
        [
            "convert",
            "{d}/a.csv",
            "{d}/b.edf",
            "--map",
            "EMG 1=emg_a",
            "--map",
            "edf.EMG1=emg_b",
            "--out",
            "{d}/o.parquet",
        ],
        {"a.csv": DELSYS, "b.edf": _edf(2020)},
        2,
        "share no clock; give --sync",
    ),
    (
        "convert-never-overlap",
        [
            "convert",
            "{d}/a.edf",
            "{d}/b.edf",
            "--map",
            "a.edf:EMG1=emg_a",
            "--map",
            "b.edf:EMG1=emg_b",
            "--out",
            "{d}/o.parquet",
        ],
        {"a.edf": _edf(2020), "b.edf": _edf(2021)},
        2,
        "never overlap in time",
    ),
    (
        "convert-sync-flat",
        [
            "convert",
            "{d}/a.csv",
            "{d}/b.edf",
            "--map",
            "EMG 1=emg_a",
            "--sync",
            "Force",
            "--sync",
            "EMG1",
            "--out",
            "{d}/o.parquet",
        ],
        {"a.csv": DELSYS, "b.edf": _edf(2020)},
        2,
        "has no edge",
    ),
    (
        "convert-sync-one-input",
        [
            "convert",
            "{d}/d.csv",
            "--map",
            "EMG 1=emg_a",
            "--sync",
            "Force",
            "--out",
            "{d}/o.parquet",
        ],
        {"d.csv": DELSYS},
        2,
        "--sync needs the pulse",
    ),
    (
        "convert-no-out",
        ["convert", "{d}/d.csv", "--map", "EMG 1=emg_a"],
        {"d.csv": DELSYS},
        2,
        "give --out OUT.parquet",
    ),
    # emg
    ("emg-no-emg-column", ["emg", "{d}/c.csv"], {"c.csv": TINY}, 2, "no emg_<muscle> column"),
    (
        "emg-too-short",
        ["emg", "{d}/e.csv"],
        {"e.csv": "t,emg_b\n0,1\n0.0005,2\n0.001,1\n"},
        2,
        "too short for this filter",
    ),
    (
        "emg-out-suffix",
        ["emg", "{d}/e.csv", "--out", "{d}/o.txt"],
        {"e.csv": TINY},
        2,
        "must end in",
    ),
    (
        "emg-nan",
        ["emg", "{d}/e.csv"],
        {"e.csv": "t,emg_b\n0,1\n0.0005,\n"},
        2,
        "non-finite value(s)",
    ),
    (
        "identify-offset-narrow",
        ["identify", "{d}/c.csv", "--offset"],
        {
            "c.csv": pd.DataFrame(
                {
                    "t": np.arange(6000) * 1e-3,
                    "q": np.repeat(np.linspace(-0.3, 0.3, 6), 1000),
                    "F": 18.0 * np.cos(np.repeat(np.linspace(-0.3, 0.3, 6), 1000)) + 3.0,
                    "pose": np.repeat(np.arange(6), 1000),
                }
            ).to_csv(index=False)
        },
        2,
        "too little to tell a sensor offset",
    ),
]


def _create(folder: Path, files: dict) -> None:
    for name, content in files.items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")


def _tree(folder: Path) -> set:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*")}


@pytest.mark.parametrize(("argv", "files", "code", "needle"),
                         [pytest.param(*case[1:], id=case[0]) for case in CASES])  # fmt: skip
def test_a_hostile_input_ends_in_one_short_line(tmp_path, capfd, argv, files, code, needle):
    _create(tmp_path, files)
    before = _tree(tmp_path)
    assert main([a.format(d=tmp_path) for a in argv]) == code
    captured = capfd.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err
    assert len(lines[0]) <= 300, lines[0]
    assert lines[0].startswith(f"armweight {argv[0]}: error: "), lines[0]
    assert needle in lines[0], lines[0]
    assert _tree(tmp_path) == before  # no output file, no folder left behind


def test_the_table_has_sixty_cases_across_every_subcommand():
    from armweight.cli import _COMMANDS

    names = {module.__name__.rpartition(".")[2].replace("_", "-") for module in _COMMANDS}
    assert len(CASES) >= 60 and len({case[0] for case in CASES}) == len(CASES)
    assert {case[1][0] for case in CASES} == names


def _describe(files: dict) -> str:
    if not files:
        return "(no file)"
    parts = []
    for name, content in files.items():
        if isinstance(content, bytes):
            text = "NUL bytes" if content[:4] == b"\0\0\0\0" else "binary"
            parts.append(f"{name}: {len(content)} bytes, {text}")
        else:
            shown = content if len(content) <= 40 else content[:37] + "..."
            parts.append(f"{name}: {shown!r}")
    return "; ".join(parts)


def render_doc() -> str:
    """The Markdown table of ``CASES`` (``docs/hostile-inputs.md``)."""
    rows = [
        "# Hostile and odd inputs",
        "",
        "Each row is a case of `tests/test_hostile_inputs.py` (run by `make test`): the command,",
        "the files it is given (`{d}` is a fresh folder), the exit code and a part of the one-line",
        "message on stderr. Every case also checks that stderr is exactly one line, has no",
        "traceback, is at most 300 characters, and that no output file or folder is left.",
        "Regenerate with `python tests/test_hostile_inputs.py`.",
        "",
        "| case | command | input | exit | message contains |",
        "|---|---|---|---|---|",
    ]
    for ident, argv, files, code, needle in CASES:
        command = " ".join(["armweight", *argv]).replace("|", "\\|")
        cells = [ident, f"`{command}`", _describe(files).replace("|", "\\|"), str(code),
                 f"`{needle}`"]  # fmt: skip
        rows.append("| " + " | ".join(c.replace("\n", "\\n") for c in cells) + " |")
    return "\n".join(rows) + "\n"


def test_the_doc_lists_every_case():
    assert DOC.read_text(encoding="utf-8") == render_doc(), (
        "run python tests/test_hostile_inputs.py"
    )


if __name__ == "__main__":
    DOC.write_text(render_doc(), encoding="utf-8")
    sys.exit(0)
