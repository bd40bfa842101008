"""Figures of J's efficacy comparison: MEI per pose and method (J Figs 4–5), holding torques."""

import numpy as np

from armweight.report._common import (
    METHOD_ORDER,
    color_of,
    label_of,
    legend_below,
    new_axes,
    ordered,
)

__all__ = ["plot_holding_torques", "plot_mei", "plot_mei_means"]


def plot_mei(mei, *, ax=None):
    """Box plots of the MEI per pose and method over subjects, J Fig. 4, with n under each box.

    Parameters
    ----------
    mei : pandas.DataFrame
        ``mei`` rows: ``subject``, ``pose``, ``method``, ``mei`` (J(9), dimensionless: 0 as
        relaxed as the passive reference, 1 as active as holding unsupported).
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.axes.Axes

    Examples
    --------
    >>> import pandas as pd
    >>> m = pd.DataFrame({"subject": ["a", "b"] * 2, "pose": "P1", "mei": [0.4, 0.5, 0.2, 0.3],
    ...                   "method": ["full"] * 2 + ["equilibrium"] * 2})
    >>> plot_mei(m).get_ylabel()
    'MEI [–]'
    """
    if ax is None:
        ax = new_axes((6.0, 3.6))
    poses = sorted(mei["pose"].unique())
    methods = ordered(mei["method"], METHOD_ORDER)
    width = 0.8 / len(methods)
    for k, method in enumerate(methods):
        data, positions = [], []
        for p, pose in enumerate(poses):
            values = mei[(mei["pose"] == pose) & (mei["method"] == method)]["mei"].to_numpy(float)
            if values.size:
                data.append(values)
                positions.append(p + (k - (len(methods) - 1) / 2) * width)
        if not data:
            continue
        color = color_of(method, k)
        ax.boxplot(
            data,
            positions=positions,
            widths=width * 0.8,
            patch_artist=True,
            boxprops={"facecolor": color, "alpha": 0.6},
            medianprops={"color": "k"},
            flierprops={"markersize": 3},
            manage_ticks=False,
        )
        # n under each box: a box of one or two subjects must not read as a distribution.
        for values, x in zip(data, positions, strict=True):
            ax.annotate(f"n={values.size}", xy=(x, values.min()), xytext=(0, -4),
                        textcoords="offset points", ha="center", va="top",
                        fontsize=6, color="0.25")  # fmt: skip
        ax.plot([], [], "s", color=color, alpha=0.6, label=label_of(method))
    ax.set_xticks(range(len(poses)), poses)
    ax.set_xlim(-0.6, len(poses) - 0.4)
    ax.margins(y=0.12)  # room for the n under the lowest boxes
    ax.set_xlabel("pose")
    ax.set_ylabel("MEI [–]")
    ax.grid(True, axis="y", linewidth=0.4, alpha=0.5)
    legend_below(ax, ncols=min(3, len(methods)), offset=-0.16, fontsize=8)
    return ax


def plot_mei_means(mei, *, ax=None):
    """Mean MEI per method over subjects with its 95 % t interval, as J Fig. 5, and each n.

    Parameters
    ----------
    mei : pandas.DataFrame
        ``mei`` rows; a subject's poses are averaged first.
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.axes.Axes

    Examples
    --------
    >>> import pandas as pd
    >>> m = pd.DataFrame({"subject": ["a", "b", "c"], "pose": "P1", "method": "full",
    ...                   "mei": [0.4, 0.5, 0.45]})
    >>> plot_mei_means(m).get_xlabel()
    'mean MEI over subjects, 95 % CI [–]'
    """
    from scipy import stats

    if ax is None:
        ax = new_axes((4.5, 2.8))
    per = mei.groupby(["method", "subject"])["mei"].mean().reset_index()
    methods = ordered(per["method"], METHOD_ORDER)
    for k, method in enumerate(methods):
        values = per[per["method"] == method]["mei"].to_numpy(float)
        mean = values.mean()
        half = (
            stats.t.ppf(0.975, values.size - 1) * values.std(ddof=1) / np.sqrt(values.size)
            if values.size > 1
            else 0.0
        )
        ax.errorbar(mean, k, xerr=half, fmt="o", capsize=4, color=color_of(method, k))
        ax.annotate(f"n={values.size}", xy=(mean, k), xytext=(0, -7), textcoords="offset points",
                    ha="center", va="top", fontsize=7, color="0.25")  # fmt: skip
    ax.set_yticks(range(len(methods)), [label_of(m) for m in methods])
    ax.set_ylim(-0.6, len(methods) - 0.4)
    ax.set_xlabel("mean MEI over subjects, 95 % CI [–]")
    ax.grid(True, axis="x", linewidth=0.4, alpha=0.5)
    return ax


def plot_holding_torques(torques, *, ax=None):
    """Residual human holding torque per pose and condition (norm of shoulder and elbow).

    Parameters
    ----------
    torques : pandas.DataFrame
        ``holding_torques`` rows: ``subject``, ``pose``, ``condition`` (``passive``,
        ``active``, methods), ``tau_h_norm_Nm`` [N·m].
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.axes.Axes
        Bars: mean over subjects; points: subjects.

    Examples
    --------
    >>> import pandas as pd
    >>> t = pd.DataFrame({"subject": "a", "pose": "P1", "condition": ["active", "full"],
    ...                   "tau_h_norm_Nm": [9.0, 2.0]})
    >>> plot_holding_torques(t).get_ylabel()
    'residual holding torque ‖τ_h‖ [N·m]'
    """
    if ax is None:
        ax = new_axes((6.0, 3.6))
    poses = sorted(torques["pose"].unique())
    conditions = ordered(torques["condition"], ("passive", "active", *METHOD_ORDER))
    width = 0.8 / len(conditions)
    for k, condition in enumerate(conditions):
        for p, pose in enumerate(poses):
            values = torques[(torques["pose"] == pose) & (torques["condition"] == condition)]
            values = values["tau_h_norm_Nm"].to_numpy(float)
            if not values.size:
                continue
            centre = p + (k - (len(conditions) - 1) / 2) * width
            ax.bar(
                centre,
                values.mean(),
                width * 0.9,
                color=color_of(condition, k),
                alpha=0.8,
                label=label_of(condition) if p == 0 else None,
            )
            ax.plot(np.full(values.size, centre), values, "o", color="k", markersize=2.5)
    ax.set_xticks(range(len(poses)), poses)
    ax.set_xlabel("pose")
    ax.set_ylabel("residual holding torque ‖τ_h‖ [N·m]")
    ax.grid(True, axis="y", linewidth=0.4, alpha=0.5)
    legend_below(ax, ncols=min(4, len(conditions)), offset=-0.16, fontsize=8)
    return ax
