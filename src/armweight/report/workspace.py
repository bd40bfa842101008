"""Figure of the horizontal workspace: one outline per condition, as J Fig. 7."""

import numpy as np

from armweight.errors import ArmweightError
from armweight.evaluate.workspace import workspace_boundary

__all__ = ["plot_workspace"]

# J Fig. 7: haptic table black solid, transparent red dotted, Equilibrium blue dashed. The
# haptic table is drawn wide and grey under the others: an Equilibrium workspace that reaches it
# (100 % of the table) stays visible on top of it instead of vanishing under the black line.
_J_STYLES = {
    "haptic_table": {"color": "0.55", "linestyle": "-", "linewidth": 4.0, "zorder": 1},
    "transparent": {"color": "tab:red", "linestyle": ":", "linewidth": 1.8, "zorder": 3},
    "equilibrium": {"color": "tab:blue", "linestyle": "--", "linewidth": 1.6, "zorder": 4},
}
_OTHER_STYLES = [
    {"color": "tab:green", "linestyle": "-."},
    {"color": "tab:purple", "linestyle": (0, (5, 1, 1, 1))},
    {"color": "tab:orange", "linestyle": (0, (1, 1))},
]


def _style(name, k):
    key = str(name).lower().replace(" ", "_").replace("-", "_")
    style = {"linewidth": 1.6, "zorder": 2}
    return style | _J_STYLES.get(key, _OTHER_STYLES[k % len(_OTHER_STYLES)])


def plot_workspace(outlines, *, ax=None, start=None, shrink=0.5, title=None):
    """Outlines of the horizontal workspace per condition [m], like J Fig. 7.

    Parameters
    ----------
    outlines : mapping of str to shapely.Polygon or array_like
        Condition name → its workspace region (from
        :func:`armweight.evaluate.workspace.workspace_boundary`) or its hand path, an (n, 2)
        array of positions [m] whose region is computed here. Names ``haptic_table``,
        ``transparent`` and ``equilibrium`` get J's styles (red dotted, blue dashed) over the
        haptic table, a wide grey line drawn under them so that an outline on it stays visible.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; a new figure is made when omitted.
    start : array_like, shape (2,), optional
        Initial hand position [m], drawn as a green star as in J Fig. 7.
    shrink : float, optional
        MATLAB shrink factor for outlines given as hand paths.
    title : str, optional

    Returns
    -------
    matplotlib.axes.Axes

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 2 * np.pi, 100, endpoint=False)
    >>> circle = np.column_stack([0.2 * np.cos(t), 0.4 + 0.2 * np.sin(t)])
    >>> ax = plot_workspace({"haptic_table": circle, "equilibrium": 0.8 * circle})
    >>> ax.get_xlabel()
    'transverse axis [m]'
    """
    if not outlines:
        raise ArmweightError("plot_workspace needs at least one outline")
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(4.5, 5.2), layout="constrained")
    for k, (name, outline) in enumerate(outlines.items()):
        if not hasattr(outline, "exterior"):
            outline = workspace_boundary(outline, shrink=shrink)
        x, y = np.asarray(outline.exterior.coords).T
        label = f"{str(name).replace('_', ' ')} ({outline.area:.3f} m²)"
        ax.plot(x, y, label=label, **_style(name, k))
    if start is not None:
        sx, sy = np.asarray(start, dtype=float)
        ax.plot([sx], [sy], marker="*", markersize=12, color="tab:green", linestyle="none",
                label="initial hand pose", zorder=5)  # fmt: skip
    ax.set_xlabel("transverse axis [m]")
    ax.set_ylabel("sagittal axis [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    if title:
        ax.set_title(title)
    # Below the axes, so that no outline hides behind it.
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncols=2, frameon=False)
    return ax
