"""Figures of force tracking: errors against F̂ and q (V Fig. 3), MAE per law (V Figs 7–8)."""

import numpy as np

from armweight.report._common import LAW_ORDER, color_of, label_of, legend_below, new_axes, ordered

__all__ = ["plot_error_vs", "plot_mae_per_law"]


def plot_error_vs(samples, *, x="F_theory_N", ax=None, max_points=4000):
    """Signed tracking error against the theoretical force or the angle, per law (V Fig. 3).

    Parameters
    ----------
    samples : pandas.DataFrame
        ``tracking_samples`` rows: ``law``, ``q_rad`` [rad], ``F_theory_N`` [N] (F̂ of V(12)
        over l), ``error_N`` (F − F̂) [N].
    x : {"F_theory_N", "q_rad"}, optional
        Against the theoretical force (V Fig. 3a) or the angle, drawn in degrees (Fig. 3b).
    ax : matplotlib.axes.Axes, optional
    max_points : int, optional
        Points drawn per law at most (evenly thinned); the lines use every sample.

    Returns
    -------
    matplotlib.axes.Axes
        One colour per law, with its least-squares line (the affine trends V learned as
        FFTF and FFCM). Transparent blocks (F̂ = 0) are left out of panel (a).

    Examples
    --------
    >>> import pandas as pd
    >>> s = pd.DataFrame({"law": "bc", "q_rad": [0.0, 0.5, 1.0], "F_theory_N": [10.0, 12, 14],
    ...                   "error_N": [-1.0, -1.5, -2.0]})
    >>> plot_error_vs(s).get_xlabel()
    'theoretical force F̂ [N]'
    """
    if ax is None:
        ax = new_axes((5.0, 3.8))
    for k, law in enumerate(ordered(samples["law"], LAW_ORDER)):
        if x == "F_theory_N" and law == "transparent":
            continue
        part = samples[samples["law"] == law]
        xs = part[x].to_numpy(float)
        xs = np.rad2deg(xs) if x == "q_rad" else xs
        ys = part["error_N"].to_numpy(float)
        step = max(1, len(xs) // max_points)
        color = color_of(law, k)
        ax.scatter(xs[::step], ys[::step], s=3, alpha=0.25, color=color, linewidths=0)
        if len(xs) > 2 and np.ptp(xs) > 0:
            slope, intercept = np.polyfit(xs, ys, 1)
            grid = np.linspace(xs.min(), xs.max(), 2)
            unit = "N/°" if x == "q_rad" else "N/N"
            ax.plot(
                grid,
                slope * grid + intercept,
                color=color,
                linewidth=2,
                label=f"{label_of(law)}: {slope:+.3f} {unit}, {intercept:+.2f} N",
            )
    ax.axhline(0.0, color="k", linewidth=0.6)
    ax.set_xlabel("theoretical force F̂ [N]" if x == "F_theory_N" else "robot angle q [°]")
    ax.set_ylabel("tracking error F − F̂ [N]")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    # Below the axes: inside, it covers the samples (panel b has four laws).
    ax.legend(fontsize=7, ncols=2, loc="upper center", bbox_to_anchor=(0.5, -0.14),
              frameon=False, title="law: slope, intercept", title_fontsize=7)  # fmt: skip
    return ax


def plot_mae_per_law(table, *, value="mae_N", by=None, ax=None, unit=None):
    """Mean absolute tracking error per law (V Fig. 8), or per target and law (V Fig. 7).

    Parameters
    ----------
    table : pandas.DataFrame
        ``tracking`` (dynamic) or ``static`` rows: ``subject``, ``law``, ``value``, and for
        ``by`` its column (``target``).
    value : str, optional
        ``mae_N`` [N] or ``mae_Nm`` [N·m] (static, V Fig. 7 is at torque level).
    by : str, optional
        A grouping column drawn along x, laws side by side within it.
    ax : matplotlib.axes.Axes, optional
    unit : str, optional
        Unit in the y label (default from ``value``'s suffix).

    Returns
    -------
    matplotlib.axes.Axes
        Bars: mean over subjects; points: subjects (a subject's blocks of one law averaged);
        error bars: standard deviation over subjects.

    Examples
    --------
    >>> import pandas as pd
    >>> t = pd.DataFrame({"subject": ["a", "b", "a", "b"], "law": ["bc", "bc", "ffcm", "ffcm"],
    ...                   "mae_N": [3.0, 3.4, 1.5, 1.9]})
    >>> plot_mae_per_law(t).get_ylabel()
    'mean absolute error [N]'
    """
    if ax is None:
        ax = new_axes((5.0, 3.6))
    keys = ["law", "subject"] + ([by] if by else [])
    per = table.groupby(keys, sort=False)[value].mean().reset_index()
    laws = ordered(per["law"], LAW_ORDER)
    groups = list(dict.fromkeys(per[by])) if by else [None]
    width = 0.8 / len(laws)
    rng = np.random.default_rng(0)  # jitter of the subject points, fixed for a stable figure
    for k, law in enumerate(laws):
        for g, group in enumerate(groups):
            part = per[(per["law"] == law) & ((per[by] == group) if by else True)]
            if not len(part):
                continue
            centre = g + (k - (len(laws) - 1) / 2) * width
            values = part[value].to_numpy(float)
            sd = values.std(ddof=1) if values.size > 1 else 0.0
            ax.bar(
                centre,
                values.mean(),
                width * 0.9,
                yerr=sd,
                capsize=3,
                color=color_of(law, k),
                alpha=0.75,
                label=label_of(law) if g == 0 else None,
            )
            jitter = rng.uniform(-0.15, 0.15, values.size) * width
            ax.plot(centre + jitter, values, "o", color="k", markersize=3)
    if by:
        ax.set_xticks(range(len(groups)), [str(g).replace("_", " ") for g in groups])
        ax.set_xlabel(by)
    else:
        ax.set_xticks([])
    unit = unit or ("N·m" if value.endswith("_Nm") else "N")
    ax.set_ylabel(f"mean absolute error [{unit}]")
    ax.grid(True, axis="y", linewidth=0.4, alpha=0.5)
    legend_below(ax, ncols=min(4, len(laws)), offset=-0.2 if by else -0.02, fontsize=8)
    return ax
