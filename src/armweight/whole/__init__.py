"""Whole sessions: a paper's sitting on a device as one resumable command.

steps  -- run_steps: steps in order into one folder, a state file, prompts, resume
v      -- V's session: calibration to validation, then analyze and report (session v)
j      -- J's session: calibration, the three methods, the efficacy holds (session j)

Above :mod:`armweight.session` (the host runs each protocol) and the offline layers it uses on
what was recorded (identify, control's learning, analysis, report); below the CLI.
"""
