"""Figures and reports (today: the sensitivity-analysis figure of J)."""

from armweight.report.sensitivity import plot_sensitivity

__all__ = ["plot_sensitivity"]
