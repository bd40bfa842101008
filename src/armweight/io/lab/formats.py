"""Which reader reads a lab file: by its suffix, and for ``.csv`` by its first lines.

=====================  =========================================  ===============
format                 files                                      reader
=====================  =========================================  ===============
``xdf``                ``.xdf``, ``.xdfz``                        ``pyxdf``
``edf``                ``.edf``, ``.bdf`` (EDF, EDF+C, BDF, BDF+C) ``pyedflib``
``c3d``                ``.c3d``                                   ``ezc3d``
``vicon``              ``.csv`` starting ``Devices`` or            armweight
                       ``Trajectories``, then a rate
``delsys``             ``.csv`` with an ``X[s]`` header row        armweight
``rosbag``             a ROS 2 bag folder (``metadata.yaml``),     ``rosbags``
                       ``.mcap`` or ``.db3``
=====================  =========================================  ===============
"""

from dataclasses import dataclass
from pathlib import Path

from armweight.errors import ArmweightError
from armweight.io.atomic import file_sha256
from armweight.io.lab import c3d, delsys, edf, rosbag, vicon, xdf

__all__ = ["FORMATS", "LabFile", "open_lab"]

#: Format name → (list function, read function).
FORMATS = {
    "xdf": (xdf.list_xdf, xdf.read_xdf),
    "edf": (edf.list_edf, edf.read_edf),
    "c3d": (c3d.list_c3d, c3d.read_c3d),
    "vicon": (vicon.list_vicon, vicon.read_vicon),
    "delsys": (delsys.list_delsys, delsys.read_delsys),
    "rosbag": (rosbag.list_rosbag, rosbag.read_rosbag),
}
_SUFFIXES = {
    ".xdf": "xdf",
    ".xdfz": "xdf",
    ".edf": "edf",
    ".bdf": "edf",
    ".c3d": "c3d",
    ".mcap": "rosbag",
    ".db3": "rosbag",
}


@dataclass(frozen=True, eq=False)
class LabFile:
    """A lab file, its format and its channels.

    Attributes
    ----------
    path : pathlib.Path
        The file (a folder for a ROS 2 bag).
    format : str
        A key of :data:`FORMATS`.
    channels : tuple of Channel
        What it holds.
    sha256 : str
        SHA-256 of its bytes (of each file of a bag folder, concatenated in name order).
    """

    path: Path
    format: str
    channels: tuple
    sha256: str

    def read(self, channels):
        """The samples of some of its channels (a list of :class:`~armweight.io.lab.Samples`).

        Parameters
        ----------
        channels : sequence of Channel
            Channels of this file.

        Returns
        -------
        list of Samples
        """
        return FORMATS[self.format][1](self.path, list(channels))


def _format(path: Path) -> str:
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return "rosbag"
        raise ArmweightError(f"{path.name}: a folder without metadata.yaml is not a ROS 2 bag")
    suffix = path.suffix.lower()
    if suffix in _SUFFIXES:
        return _SUFFIXES[suffix]
    if suffix == ".csv":
        if vicon.is_vicon_csv(path):
            return "vicon"
        if delsys.is_delsys_csv(path):
            return "delsys"
        raise ArmweightError(
            f"{path.name}: a CSV that is neither a Vicon Nexus export (a "
            "'Devices' or 'Trajectories' section) nor a Delsys export (an "
            "'X[s]' column); see docs/formats.md"
        )
    known = ", ".join(sorted({*_SUFFIXES, ".csv"}))
    raise ArmweightError(
        f"{path.name}: unknown lab format '{suffix}' (known: {known}, or a ROS 2 bag folder)"
    )


def _sha256(path: Path) -> str:
    if not path.is_dir():
        return file_sha256(path)
    import hashlib

    digest = hashlib.sha256()
    for member in sorted(p for p in path.iterdir() if p.is_file()):
        digest.update(file_sha256(member).encode())
    return digest.hexdigest()


def open_lab(path) -> LabFile:
    """Identify a lab file's format and list its channels (headers only where the format
    allows).

    Parameters
    ----------
    path : str or os.PathLike
        A file of one of :data:`FORMATS`, or a ROS 2 bag folder.

    Returns
    -------
    LabFile

    Raises
    ------
    ArmweightError
        For a missing file, an unknown format, or a file its reader cannot read.
    """
    path = Path(path)
    if not path.exists():
        raise ArmweightError(f"{path.name}: no such file ({path}); check the path")
    kind = _format(path)
    try:
        channels = tuple(FORMATS[kind][0](path))
    except PermissionError:
        raise ArmweightError(f"{path.name}: cannot be read (permission denied)") from None
    if not channels:
        raise ArmweightError(f"{path.name}: the {kind} file holds no numeric channel")
    return LabFile(path, kind, channels, _sha256(path))
