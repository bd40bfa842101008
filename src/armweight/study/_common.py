"""Small helpers shared by the study's modules."""

__all__ = ["simulated_seconds", "subject_label"]


def subject_label(seed) -> str:
    """The one label of a virtual participant in every table and figure: ``virtual-<seed>``,
    as the simulated recordings name them (:mod:`armweight.sim.protocols`)."""
    return f"virtual-{seed}"


def simulated_seconds(recording) -> float:
    """Simulated duration of a recording [s] (0 for fewer than two samples)."""
    t = recording.data["t"].to_numpy()
    return float(t[-1] - t[0]) if t.size > 1 else 0.0
