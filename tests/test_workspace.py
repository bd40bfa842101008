"""Workspace area of a hand path (J "Workspace analysis", Table 4, Fig. 7).

Expected areas are analytic (circle, L-shape), shapely's convex hull (the s = 0 limit of MATLAB's
``boundary``), or a brute-force re-implementation of MATLAB's ``boundary`` rule written here
independently of the library code (binary search on the spectrum with polygon unions instead of
the library's incremental union-find).
"""

import numpy as np
import pandas as pd
import pytest
import shapely
from matplotlib.figure import Figure
from scipy.spatial import Delaunay

from armweight.errors import ArmweightError
from armweight.evaluate.workspace import (
    workspace_area,
    workspace_boundary,
    workspace_percent,
    workspace_table,
)
from armweight.report.workspace import plot_workspace

R = 0.2  # m, radius of the circular path
# L-shape [m]: a 0.5 m square with a 0.35 m × 0.35 m notch; its convex hull is 48 % larger, so a
# result near the convex hull cannot pass for the L.
L_SHAPE = shapely.Polygon([(0, 0), (0.5, 0), (0.5, 0.15), (0.15, 0.15), (0.15, 0.5), (0, 0.5)])


def circle_path(n=500, loops=2, r=R):
    """A circle traced ``loops`` times, each loop sampled at shifted angles."""
    t = np.concatenate([np.linspace(0, 2 * np.pi, n, endpoint=False) + k * np.pi / n
                        for k in range(loops)])  # fmt: skip
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


def boundary_samples(polygon, n):
    ring = polygon.exterior
    return np.array([ring.interpolate(d).coords[0] for d in np.linspace(0, ring.length, n, False)])


def interior_samples(polygon, n, seed):
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = polygon.bounds
    p = rng.uniform([x0, y0], [x1, y1], size=(4 * n, 2))
    return p[shapely.contains_xy(polygon, p[:, 0], p[:, 1])][:n]


def matlab_boundary_area(points, s):
    """MATLAB ``boundary(x, y, s)`` area by brute force: alpha shapes as unions of triangles.

    Rule (MathWorks ``boundary``/``alphaSpectrum``/``criticalAlpha``): critical alpha = smallest
    spectrum value whose shape holds all points in one region; alpha = the value ``(1 - s)`` of
    the way up the spectrum from it, by rank; holes filled (one closed boundary).
    """
    p = np.unique(points, axis=0)
    tri = Delaunay(p).simplices
    a, b, c = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
    u, v = b - a, c - a
    area2 = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    ok = area2 > 0
    tri, a, b, c, area2 = tri[ok], a[ok], b[ok], c[ok], area2[ok]
    radius = (np.linalg.norm(b - c, axis=1) * np.linalg.norm(a - c, axis=1)
              * np.linalg.norm(a - b, axis=1) / (2 * area2))  # fmt: skip
    spectrum = np.sort(radius)
    spectrum = spectrum[np.r_[np.diff(spectrum) > 1e-9 * spectrum[1:], True]]

    def shape(alpha):
        keep = radius <= alpha
        union = shapely.union_all([shapely.Polygon(p[t]) for t in tri[keep]])
        return union, len(np.unique(tri[keep])) == len(p)

    lo, hi = 0, len(spectrum) - 1
    while lo < hi:
        mid = (lo + hi) // 2
        union, all_points = shape(spectrum[mid])
        if all_points and union.geom_type == "Polygon":
            hi = mid
        else:
            lo = mid + 1
    above = spectrum[lo:]
    union, _ = shape(above[max(int(np.ceil((1 - s) * len(above))), 1) - 1])
    return shapely.Polygon(union.exterior).area


def test_circle_area_within_one_percent():
    points = np.vstack([circle_path(), interior_samples(shapely.Point(0, 0).buffer(R), 50, 1)])
    assert workspace_area(points) == pytest.approx(np.pi * R**2, rel=0.01)
    x, y = points.T
    assert workspace_area(x, y) == workspace_area(points)


@pytest.mark.parametrize("seed", range(5))
def test_l_shape_area_within_one_percent(seed):
    # Dense boundary samples and an inside sampled more densely still (3000 points): MATLAB's rank
    # rule then cuts the notch away at s = 0.5. (With few inside points it does not; next test.)
    points = np.vstack([boundary_samples(L_SHAPE, 400), interior_samples(L_SHAPE, 3000, seed)])
    assert shapely.multipoints(points).convex_hull.area > 1.45 * L_SHAPE.area
    assert workspace_area(points) == pytest.approx(L_SHAPE.area, rel=0.01)


@pytest.mark.parametrize("s", [0.3, 0.5, 0.9, 1.0])
def test_follows_matlab_rule_where_it_is_not_the_true_area(s):
    # Boundary samples only: MATLAB's s = 0.5 keeps part of the notch (17 % too much area here),
    # and GEOS's concave_hull(ratio=1 - s) gives yet another answer (12 % too much at s = 0.5).
    points = np.vstack([boundary_samples(L_SHAPE, 300), interior_samples(L_SHAPE, 40, 7)])
    expected = matlab_boundary_area(points, s)
    assert workspace_area(points, shrink=s) == pytest.approx(expected, rel=1e-12)
    if s == 0.5:
        concave = shapely.concave_hull(shapely.multipoints(points), ratio=1 - s).area
        assert abs(concave / expected - 1) > 0.02


def test_convex_hull_is_the_s0_limit():
    points = np.vstack([boundary_samples(L_SHAPE, 200), interior_samples(L_SHAPE, 100, 3)])
    hull = shapely.multipoints(points).convex_hull.area
    assert workspace_area(points, shrink=0) == hull
    # Through the alpha-shape path (the largest spectrum value): the union of all Delaunay
    # triangles is the convex hull, to rounding.
    assert workspace_area(points, shrink=1e-9) == pytest.approx(hull, rel=1e-12)


def test_area_shrinks_with_the_shrink_factor():
    points = np.vstack([boundary_samples(L_SHAPE, 300), interior_samples(L_SHAPE, 200, 4)])
    areas = [workspace_area(points, shrink=s) for s in np.linspace(0, 1, 11)]
    assert np.all(np.diff(areas) <= 1e-15)
    assert areas[0] > 1.4 * areas[-1]


def test_boundary_is_a_polygon_through_path_points():
    points = circle_path(100, loops=1)
    region = workspace_boundary(points)
    assert region.geom_type == "Polygon" and not region.interiors
    vertices = np.asarray(region.exterior.coords)
    assert np.min(np.linalg.norm(vertices[:, None] - points[None], axis=2), axis=1).max() == 0


def test_percent():
    assert workspace_percent(0.03, 0.04) == pytest.approx(75.0)
    np.testing.assert_allclose(workspace_percent([0.01, 0.04], [0.04, 0.04]), [25.0, 100.0])
    with pytest.raises(ArmweightError, match="reference area is > 0"):
        workspace_percent(0.01, 0.0)
    with pytest.raises(ArmweightError, match="finite"):
        workspace_percent(np.nan, 0.04)


def test_table_is_percent_of_the_haptic_table():
    frames = []
    # J Table 4 layout: subjects × heights × conditions; areas scale with r².
    radii = {"haptic_table": 0.20, "transparent": 0.08, "equilibrium": 0.16}
    for subject in ("P1", "P2"):
        for height in ("abdomen", "chest", "shoulder"):
            for condition, r in radii.items():
                x, y = circle_path(300, r=r).T
                frames.append(pd.DataFrame({"subject": subject, "height": height,
                                            "condition": condition, "x": x, "y": y}))  # fmt: skip
    table = workspace_table(pd.concat(frames, ignore_index=True))
    assert list(table.columns) == [
        "subject", "height", "condition", "n_points", "area_m2", "percent_of_reference",
    ]  # fmt: skip
    assert len(table) == 18
    for condition, r in radii.items():
        rows = table[table["condition"] == condition]
        np.testing.assert_allclose(rows["area_m2"], np.pi * r**2, rtol=0.01)
        np.testing.assert_allclose(rows["percent_of_reference"], 100 * (r / 0.2) ** 2, rtol=1e-9)


def test_table_errors():
    x, y = circle_path(50, loops=1).T
    paths = pd.DataFrame({"subject": "P1", "height": "chest", "condition": "transparent",
                          "x": x, "y": y})  # fmt: skip
    with pytest.raises(ArmweightError, match="no 'haptic_table' path"):
        workspace_table(paths)
    with pytest.raises(ArmweightError, match=r"columns \['height'\]"):
        workspace_table(paths.drop(columns="height"))
    flat = paths.assign(condition="haptic_table", y=0.0)
    with pytest.raises(ArmweightError, match=r"'subject': 'P1'.*collinear"):
        workspace_table(flat)


def square_path(side, *, subject, height, condition):
    """The corners and the centre of a square of ``side`` [m]: area side² exactly (its four
    Delaunay triangles have one circumradius, so every shrink factor keeps them all)."""
    x = side * np.array([0.0, 1.0, 1.0, 0.0, 0.5])
    y = side * np.array([0.0, 0.0, 1.0, 1.0, 0.5])
    return pd.DataFrame({"subject": subject, "height": height, "condition": condition,
                         "x": x, "y": y})  # fmt: skip


def test_a_missing_or_short_path_has_area_zero():
    # J's protocol ends a trial when the start cannot be held: a condition may leave no samples
    # (or a few) at one height and a path at another. That is a workspace of area 0, not an
    # error and not a missing row; a subject who never did a condition has no row for it.
    paths = pd.concat([
        square_path(1.0, subject="P1", height="chest", condition="haptic_table"),
        square_path(0.5, subject="P1", height="chest", condition="equilibrium"),
        square_path(1.0, subject="P1", height="chest", condition="transparent").iloc[:2],
        square_path(1.0, subject="P1", height="shoulder", condition="haptic_table"),
        square_path(1.0, subject="P2", height="chest", condition="haptic_table"),
        square_path(0.5, subject="P2", height="chest", condition="transparent"),
    ], ignore_index=True)  # fmt: skip
    table = workspace_table(paths).set_index(["subject", "height", "condition"])
    expected = {  # (n_points, area_m2, percent_of_reference), by hand from the squares
        ("P1", "chest", "equilibrium"): (5, 0.25, 25.0),
        ("P1", "chest", "haptic_table"): (5, 1.0, 100.0),
        ("P1", "chest", "transparent"): (2, 0.0, 0.0),  # cut short
        ("P1", "shoulder", "equilibrium"): (0, 0.0, 0.0),  # not held at the shoulder
        ("P1", "shoulder", "haptic_table"): (5, 1.0, 100.0),
        ("P1", "shoulder", "transparent"): (0, 0.0, 0.0),
        ("P2", "chest", "haptic_table"): (5, 1.0, 100.0),
        ("P2", "chest", "transparent"): (5, 0.25, 25.0),
        ("P2", "shoulder", "haptic_table"): (0, 0.0, np.nan),  # an empty reference: no percent
        ("P2", "shoulder", "transparent"): (0, 0.0, np.nan),
    }
    assert list(table.index) == sorted(expected)  # P2 did no equilibrium: no row for it
    got = table[["n_points", "area_m2", "percent_of_reference"]].to_numpy(float)
    np.testing.assert_allclose(got, [expected[k] for k in table.index], rtol=1e-12, atol=1e-15)
    assert table["n_points"].dtype.kind == "i"


def test_a_subject_without_the_reference_raises_or_gets_nan():
    paths = pd.concat([
        square_path(1.0, subject="P1", height="chest", condition="haptic_table"),
        square_path(0.5, subject="P2", height="chest", condition="transparent"),
    ], ignore_index=True)  # fmt: skip
    with pytest.raises(ArmweightError, match=r"no 'haptic_table' path.*'subject': 'P2'"):
        workspace_table(paths)
    table = workspace_table(paths, missing_reference="nan").set_index("subject")
    assert table.loc["P1", "percent_of_reference"] == 100.0
    assert table.loc["P2", "area_m2"] == pytest.approx(0.25, rel=1e-12)
    assert np.isnan(table.loc["P2", "percent_of_reference"])
    with pytest.raises(ArmweightError, match="missing_reference"):
        workspace_table(paths, missing_reference="zero")


@pytest.mark.parametrize(
    ("points", "message"),
    [
        ([(0, 0), (1, 0)], "at least 3 distinct points"),
        ([(0, 0), (1, 0), (0, 0), (1, 0)], "at least 3 distinct points"),
        ([(0, 0), (0.1, 0.1), (0.2, 0.2), (0.3, 0.3)], "collinear"),
        ([(0, 0), (1, 0), (0, 1), (np.nan, 0.5)], "NaN"),
        (np.zeros((4, 3)), r"\(n, 2\)"),
    ],
)
def test_bad_paths(points, message):
    with pytest.raises(ArmweightError, match=message):
        workspace_area(points)


def test_bad_options():
    with pytest.raises(ArmweightError, match="shrink factor"):
        workspace_area(circle_path(), shrink=1.5)
    with pytest.raises(ArmweightError, match="differ in length"):
        workspace_area([0, 1, 0], [0, 0])


def test_plot_returns_labelled_axes(tmp_path):
    table_path = circle_path(300) + np.array([0, 0.4])
    t = np.linspace(0, 2 * np.pi, 600, endpoint=False)
    kidney = np.column_stack([0.15 * np.cos(t) * (1 + 0.3 * np.cos(2 * t)),
                              0.4 + 0.12 * np.sin(t)])  # fmt: skip
    fig = Figure(figsize=(4.5, 4.5))
    ax = fig.add_subplot()
    out = plot_workspace(
        {"haptic_table": table_path, "transparent": 0.4 * kidney + [0, 0.24],
         "equilibrium": workspace_boundary(kidney)},
        ax=ax, start=(0.0, 0.4), title="P1, chest height",
    )  # fmt: skip
    assert out is ax
    assert ax.get_xlabel() == "transverse axis [m]"
    assert ax.get_ylabel() == "sagittal axis [m]"
    assert ax.get_aspect() == 1.0
    labels = [text.get_text() for text in ax.get_legend().get_texts()]
    assert labels[0].startswith("haptic table (0.12") and labels[0].endswith("m²)")
    assert labels[-1] == "initial hand pose"
    assert [line.get_linestyle() for line in ax.lines[:3]] == ["-", ":", "--"]
    fig.savefig(tmp_path / "workspace.png", dpi=100)
    assert (tmp_path / "workspace.png").stat().st_size > 0
