"""The session host's side of a protocol: what the real-time thread walks, compiled beforehand.

schedule   -- Segment, the compiled schedule's unit, and check_schedule
protocols  -- protocols as data: load_protocol, compile_protocol, list_protocols (TOML files
              in armweight/data/protocols/, docs/session.md)
"""
