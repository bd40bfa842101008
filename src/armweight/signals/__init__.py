"""Signals: EMG and kinematics of the recordings, as the two papers process them.

Containers and windows
----------------------
Signals               -- channels (n_samples, n_channels) with their rate [Hz], names and start time
windows_from_labels   -- (start_s, end_s) windows of a ``movement`` or ``pose`` label column

Filters (Butterworth, second-order sections, zero-phase ``sosfiltfilt``)
------------------------------------------------------------------------
band_pass             -- band-pass, ``order`` per edge, −6.02 dB at the corners after both passes
low_pass              -- low-pass, −6.02 dB at the cutoff after both passes

EMG, V section 2.3.2 (:mod:`armweight.signals.emg`)
---------------------------------------------------
v_rectify             -- 20–450 Hz band-pass (order 4), centre, full-wave rectify
experiment_maxima     -- per-muscle maximum over every block of one subject
v_envelope            -- normalise by those maxima, 10 Hz low-pass (order 5)
v_envelopes           -- the three steps above over a subject's blocks
window_activity       -- RMS and peak per movement or hold, flexor and extensor averages (Fig. 10)
agonist_burst         -- the same over each movement's acceleration phase, agonist marked (Fig. 11)
remove_outliers       -- the 3-SD rule, with the number of rows removed
FLEXORS, EXTENSORS, GROUPS -- V's muscle groups

Both pipelines on one recording (:mod:`armweight.signals.emg_pipelines`, ``armweight emg``)
-----------------------------------------------------------------------------------------
emg_pipelines         -- V's normalised envelope and J's SRE per muscle, with a summary table
EmgPipelines          -- what it returns

EMG, live: V's pipeline run causally (:mod:`armweight.signals.live_emg`)
---------------------------------------------------------------------
LiveEnvelope          -- band-pass, rectify, 10 Hz low-pass, chunk by chunk, filter state carried
RestingLevel          -- a resting envelope's mean and SD; relaxed: 50 ms mean ≤ mean + 3 SD
                         (Hodges & Bui 1996)

EMG, J "EMG signal processing"
------------------------------
linear_envelope       -- smooth rectified EMG (SRE): band-pass, rectify, low-pass
trim_ends             -- drop 1/6 of the samples at each end
j_sre                 -- mean SRE per muscle of one recording (input of J(8)–J(10))

Kinematics, V section 2.3.2 and Table 5 (:mod:`armweight.signals.kinematics`)
-----------------------------------------------------------------------------
velocity              -- central differences, 5 Hz low-pass
acceleration          -- central differences of the filtered velocity
movement_kinematics   -- onset, offset, duration, peak velocity and acceleration, amplitudes
rad_s_to_rpm          -- rad/s to rev/min, the unit of V Table 5's values

The effort index of J(8)–J(10) is in :mod:`armweight.evaluate.effort`; ``docs/signals.md``
describes the pipelines and the choices made where the papers are silent.
"""

from armweight.signals._container import Signals
from armweight.signals._filters import band_pass, low_pass
from armweight.signals._windows import windows_from_labels
from armweight.signals.emg import (
    EXTENSORS,
    FLEXORS,
    GROUPS,
    agonist_burst,
    experiment_maxima,
    j_sre,
    linear_envelope,
    remove_outliers,
    trim_ends,
    v_envelope,
    v_envelopes,
    v_rectify,
    window_activity,
)
from armweight.signals.emg_pipelines import EmgPipelines, emg_pipelines
from armweight.signals.kinematics import (
    acceleration,
    movement_kinematics,
    rad_s_to_rpm,
    velocity,
)

__all__ = [
    "EXTENSORS",
    "FLEXORS",
    "GROUPS",
    "EmgPipelines",
    "Signals",
    "acceleration",
    "agonist_burst",
    "band_pass",
    "emg_pipelines",
    "experiment_maxima",
    "j_sre",
    "linear_envelope",
    "low_pass",
    "movement_kinematics",
    "rad_s_to_rpm",
    "remove_outliers",
    "trim_ends",
    "v_envelope",
    "v_envelopes",
    "v_rectify",
    "velocity",
    "window_activity",
    "windows_from_labels",
]
