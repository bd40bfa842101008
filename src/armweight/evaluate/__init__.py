"""Evaluation: how well weight support worked (today: force-tracking errors, V section 3.2)."""

from armweight.evaluate.tracking import TARGET_NAMES, relative_reductions, tracking_errors

__all__ = ["TARGET_NAMES", "relative_reductions", "tracking_errors"]
