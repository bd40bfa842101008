"""Help text in step with the code (issue 31): every option explained, every accepted value named.

The parser is walked as argparse builds it, so a new subcommand or option is checked without
being listed here; the values accepted by free-text options are read from the code that checks
them (the study's extras, the laws replay builds), not copied into the test.
"""

import argparse

import pytest

from armweight.cli import _parser, main


def _options():
    """(command, action) for every option and positional of every subcommand, nested ones too."""

    def walk(parser, path):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    yield from walk(sub, (*path, name))
            elif not isinstance(action, argparse._HelpAction):
                yield " ".join(path), action, parser

    yield from walk(_parser(), ("armweight",))


def _name(action):
    return "/".join(action.option_strings) or action.dest


def test_every_option_of_every_subcommand_has_a_help_text():
    missing = [f"{cmd} {_name(a)}" for cmd, a, _ in _options() if not (a.help or "").strip()]
    assert not missing, "options without help: " + ", ".join(missing)


def test_every_choice_of_an_option_is_shown_in_its_help():
    hidden = []
    for cmd, action, parser in _options():
        if not action.choices or isinstance(action.choices, dict):
            continue
        text = parser.format_help()
        # Without a metavar argparse lists the choices as {a,b,c}; with one, the help must.
        shown = "{" + ",".join(map(str, action.choices)) + "}" in text or all(
            str(c) in (action.help or "") for c in action.choices
        )
        if not shown:
            hidden.append(f"{cmd} {_name(action)}")
    assert not hidden, "choices not shown: " + ", ".join(hidden)


def _help_of(command, option):
    for cmd, action, _ in _options():
        if cmd == command and option in action.option_strings:
            return action.help
    raise AssertionError(f"{command} has no {option}")


def test_study_extra_names_every_condition_the_study_accepts():
    from armweight.study.extras import EXTRAS

    text = _help_of("armweight study", "--extra")
    assert [name for name in EXTRAS if name not in text] == []


def test_replay_law_names_every_law_replay_builds():
    from armweight.control.factory import LAW_NAMES

    text = _help_of("armweight replay", "--law")
    assert [name for name in LAW_NAMES if name not in text] == []


def _summary(command):
    """The one line ``armweight -h`` gives for ``command``."""
    subcommands = next(a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction))
    return next(c.help for c in subcommands._choices_actions if c.dest == command)


def test_the_simulate_summary_names_both_devices_its_protocols_run_on():
    # calibration and block run on the ABLE-like elbow, arm-calibration on the ARMin-like arm.
    line = _summary("simulate")
    assert "ABLE-like" in line and "ARMin-like" in line


@pytest.mark.parametrize("spelling", ["no_jm", "nojm"])
def test_identify_model_takes_the_tables_name_and_the_old_spelling(tmp_path, spelling):
    import json

    from armweight.io import write_recording
    from armweight.sim import synthetic_calibration

    calib = write_recording(synthetic_calibration(n_poses=8, hold_s=2.0, move_s=1.0, seed=0).data,
                            tmp_path / "calib.parquet")  # fmt: skip
    out = tmp_path / "p.json"
    assert main(["identify", str(calib), "--model", spelling, "--out", str(out)]) == 0
    # The model without misalignment: φ_h is 0 (V(9)).
    assert json.loads(out.read_text())["phi_rad"] == 0.0


def test_identify_model_shows_one_spelling():
    for cmd, action, parser in _options():
        if cmd == "armweight identify" and "--model" in action.option_strings:
            assert "{jm,no_jm}" in parser.format_usage()
            return
    raise AssertionError("identify has no --model")
