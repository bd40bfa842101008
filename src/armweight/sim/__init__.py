"""Stand-ins for hardware.

For now a model-based synthetic calibration (:mod:`armweight.sim.synthetic`), which obeys the
identified model exactly plus noise: the ground truth for testing identification.
"""

from armweight.sim.synthetic import V_CALIBRATION_RANGE_RAD, minimum_jerk, synthetic_calibration

__all__ = ["V_CALIBRATION_RANGE_RAD", "minimum_jerk", "synthetic_calibration"]
