"""Sessions on a device in real time: protocols as data, the host, the virtual device.

schedule   -- Segment, the compiled schedule's unit, and check_schedule
protocols  -- protocols as data: load_protocol, compile_protocol, list_protocols (TOML files
              in armweight/data/protocols/, docs/session.md)
plan       -- plan_session: a protocol, its law and options as the host's schedule and controllers
host       -- run_session: the native host's real-time loop over a driver, recorded
recorder   -- the session's recording: a journal while it runs, Parquet at the end
device     -- the virtual device: the simulator's plant and participant behind the UDP protocol
emg        -- EmgCompanion: an LSL EMG stream recorded beside a session, relaxed or not per instant
lsl        -- Lab Streaming Layer as the session uses it: quiet, found, described
virtual_emg -- EmgOutlet: the virtual device's participant's EMG as an LSL outlet
"""
