"""The virtual device's EMG: its participant's surface EMG as an LSL outlet, as a Trigno's app.

The native loop logs the participant's neural drives every period (``Loop.run(..., log=)``:
the ``human_drive`` section, flexor then extensor); :class:`EmgOutlet` turns each stretch of
them into EMG with the offline synthesis in streaming form
(:class:`armweight.sim.emg.EmgSynthesizer`: one implementation, chunked output equal to the
one-shot output) and pushes it as an LSL stream of type ``EMG``: float32 in microvolts, one
channel per muscle of :data:`armweight.sim.emg.MUSCLES`, described in the XDF meta-data
convention (``desc/channels/channel/{label,unit,type}``, ``desc/acquisition``), time stamps on
LSL's clock at the samples' times.

**Time stamps.** The device's loop keeps absolute deadlines on CLOCK_MONOTONIC, which is LSL's
``local_clock`` on Linux. The first stretch anchors the device's time to ``local_clock`` (its last
period's time = now); a sample at device time ``t`` is stamped ``anchor + t``. When the loop
fell behind and restarted its deadlines (an overrun: the device's time lags the wall clock), the
anchor moves forward by the lag, as the device's own clock did.
"""

__all__ = ["EmgOutlet"]

#: The lag of the device's time behind the wall clock [s] beyond which the time stamps follow
#: the wall clock again (an overrun of the loop; 10 periods at 1 kHz, a choice).
_RE_ANCHOR_S = 0.01


class EmgOutlet:
    """The participant's EMG as an LSL outlet, fed with the native loop's logged drives.

    Parameters
    ----------
    layout : dict
        The native loop's ``layout`` (name → (offset, size) in a logged row).
    participant_seed : int
        The participant, in the stream's name and source_id.
    port : int
        The device's UDP port, in the source_id (one stream per device).
    seed : int, optional
        Seed of the synthesis (gains, carriers, noise floor).
    rate_hz : float, optional
        EMG rate [Hz] (2 kHz: V's Cometa; a Trigno streams at 1926 Hz).

    Attributes
    ----------
    name, source_id : str
        The stream's name and source_id.
    """

    def __init__(self, layout, participant_seed, *, port, seed=0, rate_hz=2000.0):
        import pylsl

        from armweight.session.lsl import quiet_lsl
        from armweight.sim.emg import EmgSynthesizer

        quiet_lsl()
        self._t = layout["t"][0]
        self._drive = layout["human_drive"][0]
        self.rate_hz = float(rate_hz)
        self._seed = seed
        self._synth = None
        self._make = lambda t0: EmgSynthesizer(t0=t0, rate_hz=self.rate_hz, seed=seed)
        self.name = f"armweight-able-participant-{participant_seed}-emg"
        self.source_id = f"armweight-able-participant-{participant_seed}-udp-{port}"
        info = pylsl.StreamInfo(self.name, "EMG", 4, self.rate_hz, pylsl.cf_float32,
                                self.source_id)  # fmt: skip
        from armweight.sim.emg import MUSCLES

        channels = info.desc().append_child("channels")
        for muscle in MUSCLES:
            channel = channels.append_child("channel")
            channel.append_child_value("label", muscle)
            channel.append_child_value("unit", "microvolts")
            channel.append_child_value("type", "EMG")
        acquisition = info.desc().append_child("acquisition")
        acquisition.append_child_value("manufacturer", "armweight")
        acquisition.append_child_value("model", "virtual ABLE-like device (armweight.sim.emg)")
        info.desc().append_child_value("participant", str(participant_seed))
        self._outlet = pylsl.StreamOutlet(info, chunk_size=0, max_buffered=60)
        self._local_clock = pylsl.local_clock
        self._anchor = None
        self.samples = 0

    def push(self, log) -> None:
        """Synthesise and push the EMG of a stretch of logged periods.

        Parameters
        ----------
        log : numpy.ndarray, shape (n, loop.columns)
            The rows ``Loop.run`` wrote.
        """
        if log.shape[0] == 0:
            return
        t = log[:, self._t]
        if self._synth is None:
            self._synth = self._make(float(t[0]))
        now = self._local_clock()
        if self._anchor is None or now - (self._anchor + t[-1]) > _RE_ANCHOR_S:
            self._anchor = now - float(t[-1])
        t_emg, values = self._synth.push(t, log[:, self._drive], log[:, self._drive + 1])
        if t_emg.size == 0:
            return
        # The newest sample's time stamp; LSL derives the others from the nominal rate.
        self._outlet.push_chunk((values * 1e6).astype("float32"), self._anchor + float(t_emg[-1]))
        self.samples += t_emg.size
