"""From recordings to the tidy tables behind both papers' figures (``armweight analyze``).

The code lives in :mod:`armweight.analysis.recordings` for now; it is split into one module per
protocol next.
"""

from armweight.analysis.recordings import (
    KINDS,
    TABLE_COLUMNS,
    Analysis,
    analyze_arm_calibration,
    analyze_blocks,
    analyze_calibration,
    analyze_efficacy,
    analyze_recordings,
    analyze_workspace,
    companion_path,
    load_recording,
    output_paths,
    recording_kind,
    statistics_tables,
    write_analysis,
)

__all__ = [
    "KINDS",
    "TABLE_COLUMNS",
    "Analysis",
    "analyze_arm_calibration",
    "analyze_blocks",
    "analyze_calibration",
    "analyze_efficacy",
    "analyze_recordings",
    "analyze_workspace",
    "companion_path",
    "load_recording",
    "output_paths",
    "recording_kind",
    "statistics_tables",
    "write_analysis",
]
