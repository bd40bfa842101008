"""J's horizontal workspace of stroke-like participants (static reachability)."""

from dataclasses import replace

import numpy as np
import pytest

from armweight.errors import ArmweightError
from armweight.evaluate.workspace import workspace_area
from armweight.sim.workspace import (
    HEIGHTS,
    hand_path,
    reach_feasible,
    sample_stroke_participant,
    workspace_paths,
)

FORCES = {"upper_arm": 30.0, "forearm": 13.0}


def _area(path):
    return workspace_area(path["x"], path["y"]) if len(path) >= 3 else 0.0


@pytest.mark.parametrize("seed", [0, 1])
def test_support_never_reaches_beyond_the_haptic_table(seed):
    p = sample_stroke_participant(seed)
    table = _area(hand_path(p, "chest", "haptic_table"))
    assert table > 0.05
    for condition in ("transparent", "equilibrium"):
        area = _area(hand_path(p, "chest", condition, equilibrium=FORCES))
        # Tremor and the concave hull move the outline by millimetres: 1 % of the area.
        assert area <= 1.01 * table


def test_a_strong_arm_without_synergy_reaches_as_far_as_on_the_table():
    p = replace(sample_stroke_participant(3), elevation_capacity_Nm=1e3,
                rotation_capacity_Nm=1e3, flexion_capacity_Nm=1e3,
                extension_capacity_Nm=1e3, synergy=0.0)  # fmt: skip
    table = _area(hand_path(p, "shoulder", "haptic_table", seed=1))
    transparent = _area(hand_path(p, "shoulder", "transparent", seed=1))
    assert transparent == pytest.approx(table, rel=0.01)


def test_an_arm_too_weak_to_hold_itself_has_no_workspace_without_support():
    p = replace(sample_stroke_participant(4), elevation_capacity_Nm=0.5)
    assert hand_path(p, "shoulder", "transparent").empty
    assert not hand_path(p, "shoulder", "haptic_table").empty


def test_synergy_shrinks_the_workspace():
    p = sample_stroke_participant(5)
    loose, tight = replace(p, synergy=0.0), replace(p, synergy=1.0)
    assert _area(hand_path(tight, "chest", "transparent")) < _area(
        hand_path(loose, "chest", "transparent")
    )


def test_workspace_paths_cover_every_height_and_condition():
    p = sample_stroke_participant(6)
    paths = workspace_paths(p, equilibrium=FORCES, subject="S1")
    assert list(paths.columns) == ["subject", "height", "condition", "x", "y"]
    assert np.all(np.isfinite(paths[["x", "y"]].to_numpy()))
    # This participant holds J's start point at every height in every condition.
    cells = {(h, c) for h in HEIGHTS for c in ("haptic_table", "transparent", "equilibrium")}
    assert set(zip(paths["height"], paths["condition"], strict=True)) == cells
    assert set(paths["subject"]) == {"S1"}
    # The hand stays within the arm's reach of the shoulder (shoulder to the hand's centre;
    # 2 cm for the 4-mm tremor, 5 σ); on a plane at depth d that leaves √(reach² − d²).
    reach = p.arm.upper_arm_length_m + p.arm.forearm_length_m + p.hand_length_m
    area = {}
    for (height, condition), path in paths.groupby(["height", "condition"]):
        # 72 directions, each lap resampled every 3 mm and traced twice: many more points.
        assert len(path) >= 2 * 72
        depth = HEIGHTS[height] * p.arm.height_m
        radius = np.hypot(np.hypot(path["x"], path["y"]), depth)
        assert radius.max() < reach + 0.02
        plane = np.sqrt(reach**2 - depth**2)
        area[height, condition] = _area(path)
        # A real outline: at least 5 % of the half-disc within reach on the plane, at most it all.
        assert 0.05 * np.pi * plane**2 / 2 < area[height, condition] < np.pi * plane**2
    for height in HEIGHTS:
        # Support never takes the hand beyond the table (1 %: tremor and the hull); this
        # stroke-like arm (weakened shoulder, flexion synergy) reaches less without support.
        table = area[height, "haptic_table"]
        assert area[height, "transparent"] < area[height, "equilibrium"] <= 1.01 * table
        assert area[height, "transparent"] < 0.95 * table
    # On the table only reach limits the hand: the lower the plane, the smaller the outline.
    tables = [area[height, "haptic_table"] for height in HEIGHTS]
    assert tables == sorted(tables, reverse=True)


def test_bad_workspace_input_is_refused():
    p = sample_stroke_participant(0)
    with pytest.raises(ArmweightError, match="height must be one of"):
        hand_path(p, "knee", "transparent")
    with pytest.raises(ArmweightError, match="condition must be one of"):
        reach_feasible(p, [0.3, 0.0, -0.1], "sling")
    with pytest.raises(ArmweightError, match="needs the support forces"):
        reach_feasible(p, [0.3, 0.0, -0.1], "equilibrium")
