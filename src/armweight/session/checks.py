"""The relaxation check in protocols and sessions: the step option, the plan, the verdicts.

A protocol marks a position hold as *checked* (``check = "relaxed"``, docs/session.md, "The
relaxation check"): the native host then counts the hold only once the relaxation gate has said
"relaxed" for the hold's whole duration without a break, extends it while the user is not
relaxed (up to ``check_extend`` seconds of an attempt that did not count), repeats it in place
(up to ``check_attempts`` attempts) and then moves on, the hold's verdict "not relaxed". The
gate is fed by a :class:`~armweight.session.relaxation.RelaxationGate` beside the loop.

- :func:`parse_check` and :func:`resolve_check`: the step option in the TOML schema, and its
  values for one set of overrides (:mod:`armweight.session.protocols` calls them);
- :func:`plan_checks`: what a session does with its checked holds: enforce them (a gate among
  its companions) or, without one, run them unchecked and say so (:class:`CheckPlan`);
- :func:`verdicts_entry`: the sidecar's ``relaxation`` entry, every checked hold's verdict from
  the host's own attempt records, complete for a session stopped midway.
"""

import dataclasses
from dataclasses import dataclass

from armweight.errors import ArmweightError
from armweight.session.schedule import ATTEMPTS, EXTEND_S, STALE_S, Check

__all__ = [
    "CHECKS",
    "STEP_KEYS",
    "CheckPlan",
    "parse_check",
    "plan_checks",
    "planned_entry",
    "resolve_check",
    "verdicts_entry",
]

#: The checks a step may ask for: the user relaxed throughout the hold (V section 2.1).
CHECKS = ("relaxed",)

#: The step keys of the check (docs/session.md, the schema).
STEP_KEYS = ("check", "check_extend", "check_attempts", "check_stale")

#: What the sidecar says of the rule.
RULE = (
    "a checked hold counts once the relaxation gate said relaxed for its whole duration without "
    "a break; an attempt that can no longer do so within hold + extend_s (and lasted the hold) "
    "is repeated in place, up to attempts; then the hold's verdict is not_relaxed"
)


def parse_check(c, table, where, parameters, *, controller, reference) -> dict | None:
    """A step's check keys, checked (``c`` is the protocol loader's schema checker).

    Parameters
    ----------
    c : object
        The loader's checker (``fail``, ``text``, ``value``), whose messages name the file.
    table : dict
        The step's TOML table.
    where : str
        The step's place in the file (``steps[1].do[1]``).
    parameters : dict
        The protocol's parameters by name (a value may name one).
    controller, reference : str
        The step's: only a position hold can be checked.

    Returns
    -------
    dict or None
        ``{"extend": ..., "attempts": ..., "stale": ...}`` (numbers or parameter names), or
        None for an unchecked step.
    """
    if "check" not in table:
        for key in STEP_KEYS[1:]:
            if key in table:
                c.fail(f"{where}.{key}", 'is only for a checked step (check = "relaxed")')
        return None
    c.text(table["check"], f"{where}.check", CHECKS)
    if controller != "position" or reference != "hold":
        c.fail(f"{where}.check", 'is only for a position hold (reference = "hold")')
    return {
        "extend": c.value(table.get("check_extend", EXTEND_S), f"{where}.check_extend",
                          parameters, low=0),
        "attempts": c.value(table.get("check_attempts", ATTEMPTS), f"{where}.check_attempts",
                            parameters, low=1, whole=True),
        "stale": c.value(table.get("check_stale", STALE_S), f"{where}.check_stale", parameters,
                         low=0, strict=True),
    }  # fmt: skip


def resolve_check(spec, values) -> Check | None:
    """A parsed check with the protocol's parameter values: a :class:`Check`, or None.

    Parameters
    ----------
    spec : dict or None
        From :func:`parse_check`.
    values : dict
        The protocol's parameters, name → value (overrides applied).

    Returns
    -------
    Check or None

    Examples
    --------
    >>> resolve_check({"extend": "relax_extend_s", "attempts": 2, "stale": 0.25},
    ...               {"relax_extend_s": 3.0})
    Check(extend_s=3.0, attempts=2, stale_s=0.25)
    """
    if spec is None:
        return None

    def get(value):
        return values[value] if isinstance(value, str) else value

    return Check(extend_s=float(get(spec["extend"])), attempts=int(get(spec["attempts"])),
                 stale_s=float(get(spec["stale"])))  # fmt: skip


@dataclass(frozen=True)
class CheckPlan:
    """What a session does with its checked holds (:func:`plan_checks`).

    Attributes
    ----------
    holds : int
        Checked holds in the protocol's schedule.
    enforced : bool
        The host checks them (a relaxation gate runs beside the loop); False: they run
        unchecked, for their nominal duration.
    stale_s : float
        The gate's staleness bound for the host [s].
    note : str or None
        One line when the checks are not enforced.
    """

    holds: int = 0
    enforced: bool = False
    stale_s: float = STALE_S
    note: str | None = None


def plan_checks(segments, companions) -> tuple:
    """The schedule the host runs and the plan: checks enforced with a gate, else removed.

    A session without a relaxation source cannot check a hold (no verdict is unknown, which
    is not relaxed: every hold would run to its last attempt): its checked holds run unchecked,
    which the returned plan's note says in one line (the session prints it as ``note:`` and the
    sidecar keeps it), never silently.

    Parameters
    ----------
    segments : list of Segment
        The compiled schedule.
    companions : iterable of Companion
        The session's; a :class:`~armweight.session.relaxation.RelaxationGate` among them
        enforces the checks.

    Returns
    -------
    (list of Segment, CheckPlan)
    """
    from armweight.session.relaxation import RelaxationGate

    checked = [s for s in segments if s.check is not None]
    if not checked:
        return list(segments), CheckPlan()
    if not any(isinstance(c, RelaxationGate) for c in companions):
        note = (
            f"no relaxation source (EMG): the {len(checked)} checked hold(s) run unchecked, each "
            "for its nominal duration; give the session an EMG stream to check them"
        )
        plain = [dataclasses.replace(s, check=None) for s in segments]
        return plain, CheckPlan(holds=len(checked), enforced=False, note=note)
    stale = {s.check.stale_s for s in checked}
    if len(stale) > 1:
        raise ArmweightError(
            "the checked holds give different check_stale bounds "
            f"({', '.join(f'{v:g}' for v in sorted(stale))} s): the gate has one; give one value"
        )
    return list(segments), CheckPlan(holds=len(checked), enforced=True, stale_s=stale.pop())


def _checked_holds(segments, rate_hz):
    """(index, segment, nominal periods, the hold's fixed fields) of each checked segment."""
    for k, s in enumerate(segments):
        if s.check is not None:
            n = round(s.duration_s * rate_hz)
            fixed = {"segment": k, "pose": int(s.pose), "hold_s": round(n / rate_hz, 9),
                     "extend_s": s.check.extend_s, "max_attempts": s.check.attempts}  # fmt: skip
            yield k, s, n, fixed


def planned_entry(segments, *, rate_hz, plan) -> dict:
    """The sidecar's ``relaxation`` entry before the loop starts (the journal keeps it).

    :func:`verdicts_entry` replaces it at the session's end; a recording recovered from the
    journal of a host that died keeps this one, whose ``planned`` holds let identify read each
    hold's verdict from the rows' ``relaxed`` and ``attempt`` columns
    (:func:`armweight.identify.verdicts.select_relaxed`).

    Parameters
    ----------
    segments : list of Segment
        The schedule the host runs.
    rate_hz : float
    plan : CheckPlan

    Returns
    -------
    dict
    """
    if not plan.enforced:
        return {"checked": False, "holds_unchecked": plan.holds, "note": plan.note}
    return {"checked": True, "rule": RULE, "stale_s": plan.stale_s,
            "planned": [fixed for _, _, _, fixed in _checked_holds(segments, rate_hz)]}  # fmt: skip


def verdicts_entry(attempts, segments, *, rate_hz, plan, reason=None) -> dict:
    """The sidecar's ``relaxation`` entry: every checked hold of the schedule, its verdict.

    Parameters
    ----------
    attempts : list of dict
        The host's attempt records (``armweight._core.Host.attempts``): segment, pose,
        attempt, first_period, last_period, outcome, uncounted_periods.
    segments : list of Segment
        The schedule the host ran (the plan's, with its checks).
    rate_hz : float
        The loop's rate [Hz]: a row's ``t`` is its period's index over it.
    plan : CheckPlan
    reason : str, optional
        Why the session ended (a hold not reached says so).

    Returns
    -------
    dict
        ``checked`` (the plan enforced), ``rule``, ``stale_s``, ``note`` (unenforced), and
        ``holds``: per checked hold, in order, ``segment``, ``pose``, ``hold_s``,
        ``extend_s``, ``max_attempts``, ``verdict`` (``relaxed``, ``not_relaxed``,
        ``interrupted``, ``not_reached``), ``accepted`` (the relaxed attempt's ``attempt``
        and its window ``t_start_s``, ``t_end_s``: the last ``hold_s`` of it, in the
        recording's ``t``; None otherwise), ``extended_s`` (how long the hold ran beyond
        ``hold_s``) and ``attempts`` (each: ``attempt``, ``t_start_s``, ``t_end_s``,
        ``outcome``, ``uncounted_s``).
    """
    if not plan.enforced:
        return {"checked": False, "holds_unchecked": plan.holds, "note": plan.note}
    dt = 1.0 / float(rate_hz)

    def at(period):  # a row's t, as the recording writes it, without the float's last digits
        return round(period * dt, 9)

    by_segment = {}
    for a in attempts:
        by_segment.setdefault(int(a["segment"]), []).append(a)
    holds = []
    for k, _s, n, fixed in _checked_holds(segments, rate_hz):
        tried = by_segment.get(k, [])
        entry = {
            **fixed,
            "verdict": tried[-1]["outcome"] if tried else "not_reached",
            "accepted": None,
            "extended_s": 0.0,
            "attempts": [],
        }
        periods = 0
        for a in tried:
            first, last = int(a["first_period"]), int(a["last_period"])
            periods += last - first + 1
            entry["attempts"].append({
                "attempt": int(a["attempt"]),
                "t_start_s": at(first),
                "t_end_s": at(last),
                "outcome": a["outcome"],
                "uncounted_s": at(int(a["uncounted_periods"])),
            })  # fmt: skip
            if a["outcome"] == "relaxed":
                entry["accepted"] = {"attempt": int(a["attempt"]), "t_start_s": at(last - n + 1),
                                     "t_end_s": at(last)}  # fmt: skip
        entry["extended_s"] = at(max(0, periods - n))
        if not tried and reason is not None:
            entry["not_reached_because"] = reason
        holds.append(entry)
    return {"checked": True, "rule": RULE, "stale_s": plan.stale_s, "holds": holds}
