"""Small helpers shared by the study's modules."""

__all__ = ["simulated_seconds"]


def simulated_seconds(recording) -> float:
    """Simulated duration of a recording [s] (0 for fewer than two samples)."""
    t = recording.data["t"].to_numpy()
    return float(t[-1] - t[0]) if t.size > 1 else 0.0
