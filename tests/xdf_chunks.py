"""XDF written and parsed chunk by chunk from the format's specification, without pyxdf.

The specification (github.com/sccn/xdf, "Specifications"): the magic ``XDF:``, then chunks of
``[NumLengthBytes: 1, 4 or 8][Length: that many bytes, little-endian][Tag: uint16][content]``,
``Length`` counting the tag and the content. Tags: 1 FileHeader (XML), 2 StreamHeader (uint32
stream id, XML), 3 Samples (uint32 stream id, a variable-length sample count, then per sample
``[TimeStampBytes: 0 or 8][double time stamp][values]``), 4 ClockOffset (uint32 stream id,
double collection time, double offset value), 6 StreamFooter (uint32 stream id, XML). The
tests use :func:`write_xdf` to make files whose content is known and :func:`parse_xdf` as the
second, independent reader of real files.
"""

import struct
import xml.etree.ElementTree as ET

import numpy as np

_FORMATS = {"double64": "d", "float32": "f", "int32": "i", "int16": "h", "int8": "b", "int64": "q"}


def _chunk(tag: int, content: bytes) -> bytes:
    body = struct.pack("<H", tag) + content
    return struct.pack("<BQ", 8, len(body)) + body


def _varlen(n: int) -> bytes:
    return struct.pack("<BI", 4, n)


def write_xdf(path, streams) -> None:
    """Write an XDF file.

    Parameters
    ----------
    path : path-like
        Destination.
    streams : list of dict
        Each ``name``, ``type``, ``srate`` [Hz], ``format`` (a key of ``_FORMATS``),
        ``labels``, ``units``, ``data`` (n, k), ``stamps`` (n,) [s, the stream's clock] and
        ``offsets`` [(collection time [s], offset [s])].
    """
    out = [b"XDF:", _chunk(1, b'<?xml version="1.0"?><info><version>1.0</version></info>')]
    for sid, s in enumerate(streams, start=1):
        channels = "".join(
            f"<channel><label>{lab}</label><unit>{unit}</unit></channel>"
            for lab, unit in zip(s["labels"], s["units"], strict=True)
        )
        header = (
            f'<?xml version="1.0"?><info><name>{s["name"]}</name><type>{s["type"]}</type>'
            f"<channel_count>{len(s['labels'])}</channel_count><nominal_srate>{s['srate']}"
            f"</nominal_srate><channel_format>{s['format']}</channel_format><created_at>"
            f"0</created_at><desc><channels>{channels}</channels></desc></info>"
        )
        out.append(_chunk(2, struct.pack("<I", sid) + header.encode()))
    for sid, s in enumerate(streams, start=1):
        code = _FORMATS[s["format"]]
        data, stamps = np.asarray(s["data"]), np.asarray(s["stamps"], dtype=float)
        for start in range(0, len(stamps), 500):  # chunks of 500 samples, interleaved offsets
            body = [struct.pack("<I", sid), _varlen(len(stamps[start : start + 500]))]
            for i in range(start, min(start + 500, len(stamps))):
                body.append(struct.pack("<Bd", 8, stamps[i]))
                body.append(struct.pack(f"<{data.shape[1]}{code}", *data[i]))
            out.append(_chunk(3, b"".join(body)))
        for collected, offset in s["offsets"]:
            out.append(_chunk(4, struct.pack("<Idd", sid, collected, offset)))
        footer = (
            f'<?xml version="1.0"?><info><first_timestamp>{stamps[0]}</first_timestamp>'
            f"<last_timestamp>{stamps[-1]}</last_timestamp><sample_count>{len(stamps)}"
            "</sample_count></info>"
        )
        out.append(_chunk(6, struct.pack("<I", sid) + footer.encode()))
    with open(path, "wb") as handle:
        handle.write(b"".join(out))


def _uint(raw: bytes, at: int):
    size = raw[at]
    code = {1: "B", 4: "I", 8: "Q"}[size]
    return struct.unpack_from(f"<{code}", raw, at + 1)[0], at + 1 + size


def parse_xdf(path) -> dict:
    """Every stream of an XDF file, parsed from its chunks.

    Returns
    -------
    dict
        Stream id → ``name``, ``srate``, ``format``, ``count`` (channels), ``data`` (n, k) as
        float64, ``stamps`` (n,) (a sample without a stamp gets the previous one + 1/srate), and
        ``offsets`` [(collection time, offset)].
    """
    with open(path, "rb") as handle:
        raw = handle.read()
    assert raw[:4] == b"XDF:"
    at, streams = 4, {}
    while at < len(raw):
        length, at = _uint(raw, at)
        tag = struct.unpack_from("<H", raw, at)[0]
        content, at = raw[at + 2 : at + length], at + length
        if tag == 2:
            sid = struct.unpack_from("<I", content)[0]
            info = ET.fromstring(content[4:].decode())
            streams[sid] = {
                "name": info.findtext("name"),
                "srate": float(info.findtext("nominal_srate")),
                "format": info.findtext("channel_format"),
                "count": int(info.findtext("channel_count")),
                "rows": [],
                "stamps": [],
                "offsets": [],
            }
        elif tag == 3:
            sid = struct.unpack_from("<I", content)[0]
            s = streams[sid]
            n, pos = _uint(content, 4)
            code = _FORMATS.get(s["format"])
            for _ in range(n):
                has_stamp = content[pos]
                pos += 1
                if has_stamp:
                    stamp = struct.unpack_from("<d", content, pos)[0]
                    pos += 8
                else:
                    stamp = s["stamps"][-1] + 1.0 / s["srate"]
                s["stamps"].append(stamp)
                if code is None:  # string samples: a variable-length length, then the bytes
                    size, pos = _uint(content, pos)
                    pos += size
                    s["rows"].append([np.nan])
                    continue
                width = struct.calcsize(f"<{s['count']}{code}")
                s["rows"].append(struct.unpack_from(f"<{s['count']}{code}", content, pos))
                pos += width
        elif tag == 4:
            sid, collected, offset = struct.unpack_from("<Idd", content)
            streams[sid]["offsets"].append((collected, offset))
    for s in streams.values():
        s["data"] = np.array(s.pop("rows"), dtype=float).reshape(-1, s["count"])
        s["stamps"] = np.array(s["stamps"], dtype=float)
    return streams
