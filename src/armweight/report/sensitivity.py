"""Figure of the sensitivity analysis: the support-force estimates of every pose or pose pair."""

__all__ = ["plot_sensitivity"]


def plot_sensitivity(result, *, method="full", ax=None):
    """Scatter of the upper-arm against the forearm support-force estimates [N].

    Each point is one pose (Equilibrium) or pose pair (Full), with its temporal standard
    deviation as error bars; estimates within J's δ_f are filled, the best one is starred and
    labelled with its poses (the recording's hold labels: J's pose numbers, 1 to 27, in a
    simulated calibration), the cross is the mean. Singular pairs are not drawn
    (they have no estimate); without a best pose, the legend has no entry for it.

    Parameters
    ----------
    result : SensitivityResult
    method : {"full", "equilibrium"}, optional
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots()
    table = result.estimates
    rows = table[(table["method"] == method) & ~table["singular"]]
    x, y = rows["f_upper_arm_N"], rows["f_forearm_N"]
    ax.errorbar(x, y, xerr=rows["temporal_sd_upper_arm_N"], yerr=rows["temporal_sd_forearm_N"],
                fmt="none", ecolor="0.6", elinewidth=0.8)  # fmt: skip
    inside = rows["within_delta"].astype(bool)
    ax.scatter(x[inside], y[inside], s=22, color="tab:blue", label="within δ_f")
    ax.scatter(x[~inside], y[~inside], s=22, facecolors="none", edgecolors="tab:blue",
               label="outside δ_f")  # fmt: skip
    best = rows[rows["best"]]
    if len(best):
        poses = best["poses"].iloc[0]
        ax.scatter(best["f_upper_arm_N"], best["f_forearm_N"], marker="*", s=180,
                   color="tab:red", label=f"best (pose {poses})")  # fmt: skip
    ax.scatter([x.mean()], [y.mean()], marker="x", s=60, color="k", label="mean")
    n_singular = int(table[(table["method"] == method)]["singular"].sum())
    what = "pose pairs" if method == "full" else "poses"
    ax.set_title(f"{method.capitalize()}: {len(rows)} {what}, {n_singular} singular")
    ax.set_xlabel("upper-arm support force [N]")
    ax.set_ylabel("forearm support force [N]")
    ax.legend(fontsize=8, loc="best")
    return ax
