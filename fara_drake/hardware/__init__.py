"""Running a controller against an arm over LCM, in real time.

- `link`: the URL, the channels and the time stamps (read as samples: `sample_index`);
- `messages`: Drake's driver messages (`lcmt_iiwa_*` or `lcmt_panda_*`, torque only) and
  the driver systems of each;
- `serve`, `serve_loop`, `serve_record`: the controller side (`fara-drake serve`);
- `arm`, `safety`, `arm_record`: a simulated arm behind a driver (`fara-drake plant`):
  Drake's `IiwaCommandReceiver` / `IiwaStatusSender`, the latch, clamping, watchdog and
  range stop;
- `timing`: latency, compute time, jitter and deadline misses;
- `replay`: a session's loop in one Simulator, with its measured command ages;
- `lockstep`: a session's two sides in one process, in turn, without the clock;
- `step_cost`: the controller's compute time per step in serve's loop (benchmarks/run.py);
- `files`: a session's folder (metrics.json, timeseries.csv, timing.png).

docs/hardware.md explains the timing and what was measured.
"""
