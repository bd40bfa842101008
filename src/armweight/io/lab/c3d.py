"""C3D files (motion capture with analog channels: EMG, force plates), read with ``ezc3d``.

Each analog channel is a channel of the stream ``analog``, named ``analog.<label>`` (the
``ANALOG:LABELS`` parameter), at ``ANALOG:RATE`` with the unit of ``ANALOG:UNITS``; ``ezc3d``
applies the file's scales and offsets (``ANALOG:SCALE``, ``GEN_SCALE``, ``OFFSET``). Times are
``file`` seconds: ``(first_frame - 1) / POINT:RATE + i / ANALOG:RATE`` with the header's
1-based first frame, so that frame 1 is at 0 s, as in a Vicon Nexus CSV export of the same
trial. Marker trajectories are not converted.

Memory: ``ezc3d`` loads the whole file (its analogs as float64: 8 bytes per sample and
channel, about twice a 32-bit file's size).
"""

from pathlib import Path

import numpy as np

from armweight.errors import ArmweightError
from armweight.io.lab.channels import Channel, Samples

__all__ = ["list_c3d", "read_c3d"]


def _load(path: Path):
    import ezc3d

    try:
        return ezc3d.c3d(str(path), extract_forceplat_data=False)
    except (RuntimeError, OSError, ValueError, IndexError) as exc:
        text = " ".join(str(exc).split())[:80]
        raise ArmweightError(
            f"{path.name}: cannot be read as C3D ({text}); check the file"
        ) from None


def _channels(c3d, path: Path) -> list[Channel]:
    analog = c3d["parameters"].get("ANALOG", {})
    labels = [str(x).strip() for x in analog.get("LABELS", {}).get("value", [])]
    if not labels:
        raise ArmweightError(f"{path.name}: the C3D file has no analog channels")
    units = [str(x).strip() for x in analog.get("UNITS", {}).get("value", [])]
    units += [""] * (len(labels) - len(units))
    rate = float(np.ravel(analog["RATE"]["value"])[0])
    count = int(c3d["data"]["analogs"].shape[-1])
    return [
        Channel(f"analog.{label}", label, "analog", rate, units[k], count, "file")
        for k, label in enumerate(labels)
    ]


def list_c3d(path) -> list[Channel]:
    """The analog channels of a C3D file.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.c3d`` file.

    Returns
    -------
    list of Channel
        One per analog channel, on the ``file`` clock.
    """
    path = Path(path)
    return _channels(_load(path), path)


def read_c3d(path, channels) -> list[Samples]:
    """The samples of some analog channels of a C3D file.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.c3d`` file.
    channels : sequence of Channel
        Channels of :func:`list_c3d`.

    Returns
    -------
    list of Samples
        File times [s] (frame 1 at 0 s) and scaled values in the file's unit.
    """
    path = Path(path)
    c3d = _load(path)
    names = [c.name for c in _channels(c3d, path)]
    analogs = c3d["data"]["analogs"][0]
    point_rate = float(np.ravel(c3d["parameters"]["POINT"]["RATE"]["value"])[0])
    t0 = int(c3d["header"]["points"]["first_frame"]) / point_rate  # ezc3d's frame is 0-based
    out = []
    for channel in channels:
        values = np.array(analogs[names.index(channel.name)], dtype=float)
        out.append(Samples(t0 + np.arange(values.size) / channel.rate_hz, values, channel))
    return out
