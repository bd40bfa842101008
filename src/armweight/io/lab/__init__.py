"""Lab recordings in: C3D, Vicon and Delsys exports, XDF, EDF/BDF and ROS 2 bags.

``armweight convert`` turns the files a lab records into armweight's recording format
(``docs/formats.md``): the channels a mapping names, in SI units, on one clock.

Conversion (:mod:`armweight.io.lab.convert`)
--------------------------------------------
convert_lab        -- read, map, convert units, align clocks: a recording and its EMG companion
write_conversion   -- write both and their sidecars (provenance), all files or none
list_channels      -- every channel of some files: name, stream, rate, unit, clock
parse_map          -- ``SRC=DST`` of ``--map``
emg_companion_path -- ``<stem>_emg<suffix>``
Conversion         -- what convert_lab returns

Files and channels (:mod:`armweight.io.lab.formats`, :mod:`armweight.io.lab.channels`)
-------------------------------------------------------------------------------------
open_lab, LabFile  -- a file's format, channels and SHA-256
FORMATS            -- format name → (list, read) functions
Channel, Samples   -- a channel's description, and its samples on its file's clock
match_channel      -- the channel a ``--map`` source names
to_si              -- the SI unit and factor of a unit a file states
CLOCKS             -- ``unix``, ``lsl``, ``file``

Clock alignment (:mod:`armweight.io.lab.align`)
-----------------------------------------------
rising_edges       -- the rising edges of a sync pulse, interpolated between samples
clock_map, ClockMap -- one clock mapped onto another through matched edges (offset, drift)

One module per format reads it: :mod:`~armweight.io.lab.xdf` (``pyxdf``),
:mod:`~armweight.io.lab.edf` (``pyedflib``), :mod:`~armweight.io.lab.c3d` (``ezc3d``),
:mod:`~armweight.io.lab.vicon`, :mod:`~armweight.io.lab.delsys`,
:mod:`~armweight.io.lab.rosbag` (``rosbags``).
"""

from armweight.io.lab.align import ClockMap, clock_map, rising_edges
from armweight.io.lab.channels import CLOCKS, Channel, Samples, match_channel, to_si
from armweight.io.lab.convert import (
    Conversion,
    convert_lab,
    emg_companion_path,
    list_channels,
    parse_map,
    write_conversion,
)
from armweight.io.lab.formats import FORMATS, LabFile, open_lab

__all__ = [
    "CLOCKS",
    "FORMATS",
    "Channel",
    "ClockMap",
    "Conversion",
    "LabFile",
    "Samples",
    "clock_map",
    "convert_lab",
    "emg_companion_path",
    "list_channels",
    "match_channel",
    "open_lab",
    "parse_map",
    "rising_edges",
    "to_si",
    "write_conversion",
]
