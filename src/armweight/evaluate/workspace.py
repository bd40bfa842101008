"""Horizontal workspace of a hand path, J "Workspace analysis" and Table 4.

J measured the largest horizontal circle a stroke patient could draw at three heights and in three
conditions (haptic table, transparent robot, *Equilibrium* weight support) and reported the area
enclosed by the hand path, computed with MATLAB's ``boundary`` at its default shrink factor 0.5, as
a percent of the haptic-table area at the same height (J Table 4). This module computes that area
with the same rule (see :func:`workspace_boundary`, Notes) and the Table 4 percentages.
"""

import numpy as np
import pandas as pd
import shapely
from scipy.spatial import Delaunay

from armweight.errors import ArmweightError

__all__ = [
    "REFERENCE_CONDITION",
    "workspace_area",
    "workspace_boundary",
    "workspace_percent",
    "workspace_table",
]

#: The condition J Table 4 normalises by: the patient rests the arm on a virtual haptic table.
REFERENCE_CONDITION = "haptic_table"


#: Circumradii closer than this (relative) are one spectrum value: ties of symmetric samplings
#: must not turn into distinct ranks through rounding.
_TIE = 1e-9


def _points(x, y):
    """The finite (n, 2) points of a path, duplicates removed, or an ArmweightError."""
    if y is None:
        points = np.asarray(x, dtype=float)
        if points.ndim != 2 or points.shape[1] != 2:
            raise ArmweightError(f"a hand path is (n, 2) points [m], got shape {points.shape}")
    else:
        x, y = np.asarray(x, dtype=float).ravel(), np.asarray(y, dtype=float).ravel()
        if x.shape != y.shape:
            raise ArmweightError(f"x and y of a hand path differ in length ({x.size} vs {y.size})")
        points = np.column_stack([x, y])
    if not np.isfinite(points).all():
        raise ArmweightError(
            "a hand path has NaN or infinite coordinates; drop those samples first"
        )
    points = np.unique(points, axis=0)
    if len(points) < 3:
        raise ArmweightError(f"a workspace needs at least 3 distinct points, got {len(points)}")
    singular = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    if singular[1] <= 1e-12 * singular[0]:
        raise ArmweightError("the points of a hand path are collinear: they enclose no area")
    return points


def _circumradii(points, triangles):
    a, b, c = (points[triangles[:, i]] for i in range(3))
    ab, bc, ca = (np.linalg.norm(u - v, axis=1) for u, v in ((a, b), (b, c), (c, a)))
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    with np.errstate(divide="ignore"):
        return ab * bc * ca / (2.0 * np.abs(cross))


def _critical_alpha(radii, triangles, neighbours, n_points):
    """Smallest alpha whose alpha shape holds every point in one edge-connected region."""
    parent = np.arange(len(triangles))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    added = np.zeros(len(triangles), bool)
    covered = np.zeros(n_points, bool)
    n_covered = n_regions = 0
    order = np.argsort(radii, kind="stable")
    order = order[np.isfinite(radii[order])]
    for k, t in enumerate(order):
        added[t] = True
        n_regions += 1
        for other in neighbours[t]:
            if other >= 0 and added[other]:
                r1, r2 = root(t), root(other)
                if r1 != r2:
                    parent[r1] = r2
                    n_regions -= 1
        new = triangles[t][~covered[triangles[t]]]
        covered[new] = True
        n_covered += len(new)
        tied = k + 1 < len(order) and radii[order[k + 1]] == radii[t]
        if not tied and n_covered == n_points and n_regions == 1:
            return radii[t]
    return radii[order[-1]]


def workspace_boundary(x, y=None, *, shrink=0.5) -> shapely.Polygon:
    """Region enclosed by a horizontal hand path, as MATLAB ``boundary(x, y, shrink)`` draws it.

    Parameters
    ----------
    x, y : array_like, shape (n,)
        Hand positions [m] in the horizontal plane; or ``x`` alone as an (n, 2) array of points.
        Repeated points are ignored.
    shrink : float, optional
        MATLAB's shrink factor *s* in [0, 1]: 0 gives the convex hull, 1 the tightest single
        region that holds every point; 0.5 is MATLAB's default and what J used.

    Returns
    -------
    shapely.Polygon
        The enclosed region [m], without holes; its vertices are points of the path.

    Raises
    ------
    ArmweightError
        Fewer than 3 distinct points, collinear points, NaN coordinates, or ``shrink`` outside
        [0, 1].

    Notes
    -----
    MATLAB's ``boundary`` (R2014b and later) is an alpha shape. It builds the shape at infinite
    alpha, takes the critical alpha ``criticalAlpha(shp, 'one-region')`` (the smallest alpha for
    which the shape holds all points in a single region) and the alpha spectrum (the distinct
    alphas at which the shape changes), and uses the alpha found ``(1 - s)`` of the way along the
    spectrum values from the critical alpha up to the largest one, by rank:
    ``alpha = spectrum[max(ceil((1 - s) n), 1)]`` (1-based) over the ``n`` spectrum values
    ≥ the critical alpha, ascending. The region is the union of the Delaunay triangles whose
    circumradius is ≤ alpha (a regularised alpha shape). ``boundary`` returns one closed loop of
    point indices and the area it encloses, so holes are filled here.

    This function re-implements that rule: a Delaunay triangulation (``scipy.spatial.Delaunay``),
    the circumradius of every triangle (the spectrum is their distinct values), the critical alpha
    by adding triangles in increasing circumradius until every point is covered and the triangles
    form one edge-connected region, then the union (shapely) of the triangles up to the chosen
    alpha. Flat triangles (infinite circumradius, no area) are not part of the spectrum, and
    circumradii within a relative 1e-9 of each other count as one value (a symmetric sampling has
    exact ties that rounding would otherwise split into distinct ranks).
    ``s = 0`` is the convex hull exactly.

    Why not ``shapely.concave_hull(points, ratio=1 - s)``: GEOS's ``ratio`` is a fraction of the
    *length range* of the Delaunay edges (its threshold is ``min + ratio (max - min)``, and it
    erodes border triangles by the length of their outer edge), while MATLAB's ``s`` is a *rank*
    in the spectrum of circumradii. Both are the convex hull at the end s = 0 (ratio = 1), but in
    between they differ in a way that depends on how the points are spread, so no fixed mapping
    from ``s`` to ``ratio`` reproduces MATLAB. Measured against this rule at ``s = 0.5``:
    on dense, noisy four-loop hand paths ``ratio = 0.5`` gives areas 0.6 % to 2.5 % larger
    (close to the convex hull); on an L-shaped outline sampled at 400 points it gives 6 % less;
    and where the rule's area of an L moves between +0.1 % and +12 % with the random sampling of
    its inside, ``ratio = 0.5`` stays at +12 %. At ``s = 1`` GEOS's
    tightest hull (``ratio = 0``) cuts between sparse interior points and can lose half the area
    that MATLAB keeps. See ``docs/workspace.md``.

    A consequence of MATLAB's rule worth knowing: at ``s = 0.5`` a large concave notch may be
    only partly cut away. An L-shape traced as an outline comes out 17 % to 19 % too large, and
    between +0.1 % and +12 % when its inside is sampled as well, depending on the random sample.
    Convex regions come out right.

    References
    ----------
    J: Just F. et al. (2020), J NeuroEng Rehabil 17:109, doi:10.1186/s12984-020-00734-7,
    "Workspace analysis". MathWorks documentation of ``boundary``, ``alphaShape``,
    ``alphaSpectrum`` and ``criticalAlpha``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    >>> region = workspace_boundary(0.2 * np.cos(t), 0.2 * np.sin(t))
    >>> round(region.area, 4), round(np.pi * 0.2**2, 4)
    (0.1257, 0.1257)
    """
    points = _points(x, y)
    if not 0.0 <= float(shrink) <= 1.0:
        raise ArmweightError(f"the shrink factor is in [0, 1] (MATLAB's s), got {shrink!r}")
    if shrink == 0:
        return shapely.convex_hull(shapely.multipoints(points))
    triangulation = Delaunay(points)
    triangles, neighbours = triangulation.simplices, triangulation.neighbors
    radii = _circumradii(points, triangles)
    critical = _critical_alpha(radii, triangles, neighbours, len(points))
    spectrum = np.sort(radii[np.isfinite(radii) & (radii >= critical)])
    spectrum = spectrum[np.r_[np.diff(spectrum) > _TIE * spectrum[1:], True]]  # largest of a tie
    rank = max(int(np.ceil((1.0 - float(shrink)) * len(spectrum))), 1)
    alpha = spectrum[rank - 1]
    kept = points[triangles[radii <= alpha]]
    # Delaunay triangles share their edges exactly: a valid coverage, whose union GEOS
    # computes from the edges alone (an order of magnitude faster than a general union).
    region = shapely.coverage_union_all(
        shapely.polygons(np.concatenate([kept, kept[:, :1]], axis=1))
    )
    if region.geom_type != "Polygon":  # one edge-connected region by construction
        raise ArmweightError(f"the workspace outline came out as a {region.geom_type}")
    return shapely.Polygon(region.exterior)


def workspace_area(x, y=None, *, shrink=0.5) -> float:
    """Area [m²] enclosed by a horizontal hand path (MATLAB ``boundary`` rule).

    Parameters
    ----------
    x, y : array_like, shape (n,)
        Hand positions [m]; or ``x`` alone as an (n, 2) array.
    shrink : float, optional
        MATLAB's shrink factor in [0, 1]; see :func:`workspace_boundary`.

    Returns
    -------
    float
        Area [m²] of :func:`workspace_boundary`.

    Examples
    --------
    >>> square = [(0, 0), (0.3, 0), (0.3, 0.3), (0, 0.3), (0.15, 0.15)]
    >>> round(workspace_area(square), 6)
    0.09
    """
    return float(workspace_boundary(x, y, shrink=shrink).area)


def workspace_percent(area, reference_area):
    """Area as a percent of a reference area, J Table 4 (reference: the haptic table).

    Parameters
    ----------
    area : float or array_like
        Workspace area(s) [m²].
    reference_area : float or array_like
        Area [m²] of the reference condition, > 0.

    Returns
    -------
    float or numpy.ndarray
        ``100 area / reference_area`` [%].

    Examples
    --------
    >>> workspace_percent(0.03, 0.04)
    75.0
    """
    area = np.asarray(area, dtype=float)
    reference_area = np.asarray(reference_area, dtype=float)
    if not (np.isfinite(area).all() and np.isfinite(reference_area).all()):
        raise ArmweightError("workspace areas must be finite numbers")
    if (area < 0).any() or (reference_area <= 0).any():
        raise ArmweightError("workspace areas are ≥ 0 and a reference area is > 0 [m²]")
    percent = 100.0 * area / reference_area
    return float(percent) if percent.ndim == 0 else percent


def workspace_table(
    paths,
    *,
    reference=REFERENCE_CONDITION,
    shrink=0.5,
    by=("subject", "height", "condition"),
    x="x",
    y="y",
    missing_reference="raise",
) -> pd.DataFrame:
    """One row per hand path with its area and its percent of the reference condition (J Table 4).

    Parameters
    ----------
    paths : pandas.DataFrame
        Long table of hand positions, one row per sample: the ``by`` columns and ``x``, ``y`` [m].
        All repetitions of a condition (J: two clockwise and two anticlockwise circles) are one
        path.
    reference : str, optional
        Value of the last ``by`` column (the condition) to normalise by; J used the haptic table.
    shrink : float, optional
        MATLAB's shrink factor; see :func:`workspace_boundary`.
    by : sequence of str, optional
        Columns that identify a path; the first one is the subject, the last one the condition.
    x, y : str, optional
        Names of the coordinate columns [m].
    missing_reference : {"raise", "nan"}, optional
        What a subject who never did the ``reference`` condition gets: an error, or NaN
        percentages.

    Returns
    -------
    pandas.DataFrame
        The ``by`` columns, ``n_points``, ``area_m2`` [m²] and ``percent_of_reference`` [%] (the
        area as a percent of the ``reference`` area of the same subject and height; 100 for the
        reference, NaN where the reference area is 0), sorted by the ``by`` columns.

    Raises
    ------
    ArmweightError
        Missing columns, a subject and height without the reference condition (with
        ``missing_reference="raise"``), or a path of 3 samples or more that encloses no area.

    Notes
    -----
    A path may be missing or cut short: in J's protocol the patient starts from a point at each
    height and the trial ends when the arm cannot be held there, so a condition can leave no
    samples at one height and a path at another. The table therefore has a row for every
    combination of the ``by`` levels in ``paths`` for which the subject has that condition at
    some level, and a path with fewer than 3 samples has area 0 (``n_points`` tells how many it
    has). A subject who never did a condition has no row for it.

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    >>> paths = pd.concat([pd.DataFrame({"subject": "P1", "height": "chest", "condition": c,
    ...                                  "x": r * np.cos(t), "y": r * np.sin(t)})
    ...                    for c, r in [("haptic_table", 0.2), ("equilibrium", 0.1)]])
    >>> workspace_table(paths)["percent_of_reference"].round(1).tolist()
    [25.0, 100.0]

    A condition held at the chest but not at the shoulder has area 0 there:

    >>> shoulder = paths[paths["condition"] == "haptic_table"].assign(height="shoulder")
    >>> table = workspace_table(pd.concat([paths, shoulder]))
    >>> table[["height", "condition", "n_points", "percent_of_reference"]].round(1)
         height     condition  n_points  percent_of_reference
    0     chest   equilibrium       200                  25.0
    1     chest  haptic_table       200                 100.0
    2  shoulder   equilibrium         0                   0.0
    3  shoulder  haptic_table       200                 100.0
    """
    by = list(by)
    missing = [c for c in [*by, x, y] if c not in paths]
    if missing:
        raise ArmweightError(f"hand paths need the columns {missing} (have {list(paths.columns)})")
    if missing_reference not in ("raise", "nan"):
        raise ArmweightError(f"missing_reference is 'raise' or 'nan', got {missing_reference!r}")
    table = _path_areas(paths, by=by, x=x, y=y, shrink=shrink)
    condition, groups = by[-1], by[:-1]
    references = table.loc[table[condition] == reference, [*groups, "area_m2"]]
    references = references.rename(columns={"area_m2": "reference_m2"})
    if groups:
        table = table.merge(references, on=groups, how="left")
    else:
        table["reference_m2"] = references["reference_m2"].iloc[0] if len(references) else np.nan
    lacking = table[table["reference_m2"].isna()]
    if len(lacking) and missing_reference == "raise":
        where = f" for {dict(zip(groups, lacking.iloc[0][groups], strict=True))}" if groups else ""
        raise ArmweightError(f"no '{reference}' path to normalise by{where}")
    area, reference_m2 = table["area_m2"].to_numpy(float), table["reference_m2"].to_numpy(float)
    usable = reference_m2 > 0  # NaN (no reference) and an empty reference path give no percent
    percent = np.full(len(table), np.nan)
    percent[usable] = workspace_percent(area[usable], reference_m2[usable])
    table["percent_of_reference"] = percent
    return table.drop(columns="reference_m2")


def _path_areas(paths, *, by, x, y, shrink):
    """``by``, ``n_points``, ``area_m2`` of every path a subject has a condition for (Notes of
    :func:`workspace_table`): the product of the levels, kept where the subject (``by[0]``) has
    the condition (``by[-1]``) somewhere; fewer than 3 samples have area 0."""
    samples = dict(iter(paths.groupby(by, sort=True)))
    done = set(zip(paths[by[0]], paths[by[-1]], strict=True))
    levels = pd.MultiIndex.from_product([sorted(paths[c].unique()) for c in by], names=by)
    rows = []
    for key in levels:
        if (key[0], key[-1]) not in done:
            continue
        path = samples.get(key)
        n = 0 if path is None else len(path)
        try:
            area = workspace_area(path[x], path[y], shrink=shrink) if n >= 3 else 0.0
        except ArmweightError as error:
            raise ArmweightError(f"{dict(zip(by, key, strict=True))}: {error}") from None
        rows.append((*key, n, area))
    return pd.DataFrame(rows, columns=[*by, "n_points", "area_m2"])
