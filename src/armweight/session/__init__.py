"""The session host's Python side: the compiled schedule and the crash-safe recorder."""
