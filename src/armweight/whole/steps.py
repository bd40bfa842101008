"""A whole session as one resumable command: steps in order, a state file, prompts, progress.

A whole session (:mod:`armweight.whole.v`, :mod:`armweight.whole.j`) is a
list of :class:`Step`: protocols run on the device (they move the robot) and computations on
what they recorded (identify, learn-ff, analyze, report). :func:`run_steps` runs them in order
into one folder and keeps ``DIR/session_state.json`` (written atomically after every step): a
rerun of the same command skips the steps done and resumes at the first one that is not. A
step counts as done only once it completed and its files exist; a recording that ended early
(Ctrl-C, a fault) is redone from its start. Options that done steps depend on may not change
between runs (refused in one line). Before each step that moves the robot the user is asked
(``yes`` skips the question, for scripted runs); a closed stdin is refused.

The folder (the study's layout, ``docs/study.md``, with the session's files beside it)::

    DIR/session_state.json   the steps done, the options, the validation order
    DIR/recordings/          one recording (+ sidecar) per protocol step
    DIR/params/              the identified and learned parameter files
    DIR/tables/              analyze's tables and analysis.json, the session's own tables
    DIR/index.html           the report
"""

import json
import shutil
import sys
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from armweight.errors import ArmweightError
from armweight.io.atomic import write_text_atomic

__all__ = ["STATE_FILE", "Step", "StepContext", "WholeResult", "read_state", "run_steps"]

#: The state file in the session's folder.
STATE_FILE = "session_state.json"

#: Version of the state file's layout.
STATE_SCHEMA = 1

#: The folders of a whole session.
FOLDERS = ("recordings", "params", "tables")


@dataclass(frozen=True)
class Step:
    """One step of a whole session.

    Attributes
    ----------
    name : str
        Its key in the state file (``calibration``, ``bc-1``...).
    title : str
        What it does, one line.
    action : callable
        ``action(context: StepContext) -> dict``: does the step; what it returns is kept in
        the state file.
    moves : bool
        It moves the robot: the user is asked first (unless ``yes``).
    outputs : tuple of str
        Its files, relative to the folder: the step is done only when they exist.
    ask : str, optional
        What the user must do before it (``remove the arm``), said in the question.
    """

    name: str
    title: str
    action: object
    moves: bool = False
    outputs: tuple = ()
    ask: str | None = None


@dataclass
class StepContext:
    """What a step's action is given.

    Attributes
    ----------
    out : pathlib.Path
        The session's folder.
    index, total : int
        The step's number (from 1) and the number of steps.
    step : Step
    state : dict
        The state file's content: ``steps[name]["record"]`` holds what earlier steps returned.
    log : callable
        One line of output.
    """

    out: Path
    index: int
    total: int
    step: Step
    state: dict
    log: object = print

    def path(self, relative) -> Path:
        """A file of the session's folder."""
        return self.out / relative

    def record(self, name) -> dict:
        """What step ``name`` returned when it was done."""
        return self.state["steps"][name]["record"]

    def progress(self, done_s, total_s, segment, phase):
        """A protocol's progress line, prefixed by where the session is (step k of n)."""
        self.log(f"  [{self.index}/{self.total} {self.step.name}] {done_s:7.1f} / {total_s:.1f} s"
                 f"  segment {segment} ({phase})")  # fmt: skip


class StepIncompleteError(Exception):
    """A protocol step's recording ended before its protocol did (``reason`` as the host says)."""

    def __init__(self, reason):
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True)
class WholeResult:
    """How far a whole session got.

    Attributes
    ----------
    complete : bool
        Every step is done.
    ran, skipped : list of str
        Steps run in this call, and steps found done.
    stopped_at : str or None
        The step where it stopped (declined, interrupted, ended early).
    reason : str or None
        ``declined``, ``stop_requested`` (Ctrl-C, SIGTERM), ``interrupted`` or the host's reason.
    state : dict
    """

    complete: bool
    ran: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    stopped_at: str | None = None
    reason: str | None = None
    state: dict = field(default_factory=dict)


def read_state(out) -> dict | None:
    """The state file of the session's folder ``out``, or None when there is none.

    Parameters
    ----------
    out : str or os.PathLike

    Returns
    -------
    dict or None

    Raises
    ------
    ArmweightError
        A state file that is not one (another tool's file, a newer layout).
    """
    path = Path(out) / STATE_FILE
    if not path.is_file():
        return None
    try:
        state = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ArmweightError(f"{path} cannot be read ({error}); give another --out") from None
    if not isinstance(state, dict) or state.get("kind") != "armweight-session":
        raise ArmweightError(f"{path} is not a whole session's state file; give another --out")
    if state.get("schema_version") != STATE_SCHEMA:
        raise ArmweightError(
            f"{path}: state file version {state.get('schema_version')}, this armweight reads "
            f"{STATE_SCHEMA}; give another --out"
        )
    return state


def _write_state(out, state) -> None:
    write_text_atomic(Path(out) / STATE_FILE, json.dumps(state, indent=2, default=str) + "\n")


def _now() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def _check_options(state, session, options, path) -> None:
    """A rerun keeps the options its done steps were run with (one line naming the first)."""
    if state["session"] != session:
        raise ArmweightError(
            f"{path} holds an 'armweight session {state['session']}' session, not "
            f"'{session}': give another --out"
        )
    done = [name for name, entry in state["steps"].items() if entry.get("done")]
    if not done:
        return
    old = state["options"]
    for key in sorted(set(old) | set(options)):
        if old.get(key) != options.get(key):
            raise ArmweightError(
                f"option {key} was {old.get(key)!r} for the steps done in {path.parent} "
                f"({', '.join(done[:3])}{'...' if len(done) > 3 else ''}), now "
                f"{options.get(key)!r}: rerun with the same options to resume, or give another "
                "--out"
            )


def ask_stdin(question) -> str | None:
    """Ask on stdout, read one answer from stdin; None when stdin is closed."""
    print(question, end="", flush=True)
    try:
        answer = sys.stdin.readline() if sys.stdin is not None else ""
    except (OSError, EOFError, ValueError):  # no stdin, or one that cannot be read
        answer = ""
    return answer.strip() if answer else None


def run_steps(steps, *, out, session, options, yes=False, ask=ask_stdin, log=print,
              extra_state=None) -> WholeResult:  # fmt: skip
    """Run a whole session's steps in order into ``out``, resuming where a run stopped.

    Parameters
    ----------
    steps : list of Step
    out : str or os.PathLike
        The session's folder (created, with :data:`FOLDERS`, if its parent exists).
    session : str
        The session's kind (``v``, ``j``), kept in the state file.
    options : dict
        JSON-able: everything the steps' results depend on; a rerun with other values is
        refused once a step is done.
    yes : bool, optional
        Do not ask before the steps that move the robot.
    ask : callable, optional
        ``ask(question) -> answer`` (None: stdin closed).
    log : callable, optional
        Receives each line of progress.
    extra_state : dict, optional
        More entries of the state file, fixed by the options (the validation order).

    Returns
    -------
    WholeResult

    Raises
    ------
    ArmweightError
        A folder that cannot be made, a state file of another session or with other options,
        a closed stdin before a step that moves the robot without ``yes``.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ArmweightError(f"--out {out} is a file; give a folder")
    if not out.exists() and not out.parent.is_dir():
        raise ArmweightError(f"--out {out}: folder {out.parent} does not exist; create it first")
    created = not out.exists()
    try:
        return _run(steps, out, session, options, yes, ask, log, extra_state)
    except ArmweightError:
        # Refused before any step was done in a folder this call made: leave nothing behind.
        if created and out.is_dir():
            state = read_state(out) or {"steps": {}}
            if not any(entry.get("done") for entry in state["steps"].values()):
                shutil.rmtree(out)
        raise


def _run(steps, out, session, options, yes, ask, log, extra_state):
    state = read_state(out)
    if state is None:
        state = {"schema_version": STATE_SCHEMA, "kind": "armweight-session",
                 "session": session, "created_utc": _now(), "options": options,
                 "steps": {}}  # fmt: skip
    _check_options(state, session, options, out / STATE_FILE)
    state["options"] = options
    state.update(extra_state or {})
    state["plan"] = [s.name for s in steps]
    for folder in FOLDERS:
        (out / folder).mkdir(parents=True, exist_ok=True)
    _write_state(out, state)
    ran, skipped, total = [], [], len(steps)
    for index, step in enumerate(steps, 1):
        entry = state["steps"].get(step.name, {})
        where = f"step {index}/{total} {step.name}"
        if entry.get("done") and all((out / p).exists() for p in step.outputs):
            skipped.append(step.name)
            log(f"{where}: done ({entry.get('finished_utc', '')}), skipped")
            continue
        log(f"{where}: {step.title}")
        if step.moves and not yes:
            reason = f" ({step.ask})" if step.ask else ""
            answer = ask(f"{where} moves the robot{reason}. Go on? [y/N] ")
            if answer is None:
                raise ArmweightError(
                    f"stdin is closed and {where} moves the robot: answer at a terminal, or "
                    "give --yes for a scripted run"
                )
            if answer.lower() not in ("y", "yes"):
                log(f"{where} not started (answer {answer!r}): nothing moved; rerun the "
                    "command to resume here")  # fmt: skip
                return WholeResult(False, ran, skipped, step.name, "declined", state)
        for relative in step.outputs:
            _remove_stale(out / relative)
        context = StepContext(out=out, index=index, total=total, step=step, state=state, log=log)
        try:
            record = step.action(context) or {}
        except (StepIncompleteError, KeyboardInterrupt) as stop:
            reason = stop.reason if isinstance(stop, StepIncompleteError) else "interrupted"
            state["steps"][step.name] = {"done": False, "reason": reason, "stopped_utc": _now()}
            state["resume_at"] = step.name
            _write_state(out, state)
            log(f"{where} ended early ({reason}): rerun the same command to resume at this "
                "step")  # fmt: skip
            return WholeResult(False, ran, skipped, step.name, reason, state)
        except ArmweightError as error:
            # The step failed (a device that does not answer, data it cannot use): the state
            # says where, and the one line why.
            state["steps"][step.name] = {"done": False, "reason": str(error),
                                         "stopped_utc": _now()}  # fmt: skip
            state["resume_at"] = step.name
            _write_state(out, state)
            raise
        state["steps"][step.name] = {"done": True, "finished_utc": _now(), "record": record,
                                     "outputs": list(step.outputs)}  # fmt: skip
        state.pop("resume_at", None)
        _write_state(out, state)
        ran.append(step.name)
    state["complete_utc"] = _now()
    _write_state(out, state)
    log(f"all {total} steps done: {out / 'index.html'}")
    return WholeResult(True, ran, skipped, None, None, state)


def _remove_stale(path) -> None:
    """What an unfinished step left (a recording ended early, its sidecar and journal)."""
    from armweight.io import sidecar_path
    from armweight.session.recorder import journal_paths

    if path.suffix in (".parquet", ".csv"):
        for leftover in (*journal_paths(path), sidecar_path(path)):
            leftover.unlink(missing_ok=True)
    if path.is_file():
        path.unlink()


def record_protocol(context, plan, relative, *, uri, connection, companions=()):
    """Run a protocol step's plan into ``relative`` (under the folder); the step's record.

    Parameters
    ----------
    context : StepContext
    plan : SessionPlan
    relative : str
        The recording, relative to the session's folder.
    uri : str
        The device.
    connection : dict
        :func:`~armweight.session.host.run_session`'s options (``driver``, ``priority``,
        ``watchdog_periods``, ``ramp_in_s``, ``ramp_out_s``).
    companions : iterable of Companion, optional

    Returns
    -------
    dict
        ``recording``, ``reason``, ``periods`` and the loop's figures.

    Raises
    ------
    StepIncompleteError
        The recording ended before the protocol did (Ctrl-C, a fault).
    """
    from armweight.session.plan import result_lines

    context.log(f"  {plan.name}: {len(plan.segments)} segments, {plan.duration_s:.1f} s, on {uri}")
    every = _Every(5.0, context.progress)
    result = plan.run(uri=uri, out=context.path(relative), companions=companions,
                      progress=every, **connection)  # fmt: skip
    for line in result_lines(result):
        context.log(f"  {line}")
    if not result.complete:
        raise StepIncompleteError(result.reason)
    period = result.timing["period"]
    return {"recording": relative, "reason": result.reason, "periods": result.periods,
            "period_p50_s": period["p50_s"], "period_max_s": period["max_s"],
            "lost": result.counters["lost"]}  # fmt: skip


class _Every:
    """Call ``report`` at most once per ``seconds`` of the session."""

    def __init__(self, seconds, report):
        self.seconds, self.report, self.last = seconds, report, -seconds

    def __call__(self, done_s, total_s, segment, phase):
        if done_s - self.last >= self.seconds:
            self.last = done_s
            self.report(done_s, total_s, segment, phase)


def pause_step(name, seconds, *, log_every_s=30.0) -> Step:
    """A pause between blocks (V section 2.3.2: 3 min): nothing moves, the time is shown.

    Parameters
    ----------
    name : str
    seconds : float
        The pause [s].
    log_every_s : float, optional
        A line of progress this often [s].

    Returns
    -------
    Step
    """
    import time

    def pause(context):
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            context.log(f"  [{context.index}/{context.total} {name}] pause, {left:.0f} s left")
            time.sleep(min(left, log_every_s))
        return {"pause_s": seconds}

    return Step(name, f"a pause of {seconds:g} s (the participant rests; nothing moves)", pause)


def split_overrides(items, protocols, session_keys) -> tuple:
    """``--set`` texts split between the session's protocols and the session itself.

    ``KEY=VALUE`` goes to every protocol of the session that takes ``KEY`` (and to the session
    when ``KEY`` is one of ``session_keys``); ``PROTOCOL:KEY=VALUE`` to that protocol only.

    Parameters
    ----------
    items : list of str
    protocols : sequence of str
        The session's protocol names (``v-calibration``...).
    session_keys : dict
        The session's own keys → their converter (``int``, ``float``).

    Returns
    -------
    per_protocol : dict
        Protocol name → overrides (texts, checked by the protocol when it compiles).
    session : dict
        Session key → converted value.

    Raises
    ------
    ArmweightError
        A text without ``=``, a key no protocol of the session takes, a bad session value.
    """
    from armweight.session.protocols import load_protocol

    takes = {name: {p.name for p in load_protocol(name).parameters} for name in protocols}
    per_protocol, session = {name: {} for name in protocols}, {}
    for item in items:
        key, sep, value = str(item).partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not key:
            raise ArmweightError(f"--set {item!r}: give KEY=VALUE or PROTOCOL:KEY=VALUE")
        target, _, key = key.rpartition(":")
        if target and target not in takes:
            raise ArmweightError(
                f"--set {item!r}: {target} is not a protocol of this session ("
                f"{', '.join(protocols)})"
            )
        hit = [name for name in ([target] if target else protocols) if key in takes[name]]
        if key in session_keys and not target:
            try:
                session[key] = session_keys[key](value)
            except ValueError:
                raise ArmweightError(
                    f"--set {key}={value!r}: give a {session_keys[key].__name__}"
                ) from None
        elif not hit:
            known = sorted(set().union(*takes.values()) | set(session_keys))
            raise ArmweightError(
                f"--set {item!r}: no step of this session takes {key}; it takes {', '.join(known)}"
            )
        for name in hit:
            per_protocol[name][key] = value
    return per_protocol, session


def law_order(seed, laws) -> list:
    """A seeded random order of ``laws``: the first permutation of
    ``numpy.random.default_rng([seed, 3])``, as the study draws its first participant's
    validation order (:func:`armweight.study.run.run_v`)."""
    import numpy as np

    rng = np.random.default_rng([int(seed), 3])
    return [str(x) for x in rng.permutation(list(laws))]


def write_report_page(out, *, title) -> Path:
    """``DIR/index.html`` from the tables in ``DIR/tables`` (the study's layout)."""
    from armweight.report.html import read_tables, render_report

    tables, summary = read_tables(Path(out) / "tables")
    path = Path(out) / "index.html"
    write_text_atomic(path, render_report(tables, title=title, summary=summary))
    return path
