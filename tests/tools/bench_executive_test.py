#!/usr/bin/env python3
"""handeye-bench executive prints the documented JSON object, with figures
that belong together (not a speed check: the machines are noisy)."""
import json
import subprocess
import sys

bench = sys.argv[1]
out = subprocess.run([bench, "executive", "--seconds", "1", "--period-us", "1000", "--json"],
                     check=True, capture_output=True, text=True).stdout
r = json.loads(out)
assert set(r) == {"period_us", "cycles", "overruns", "wake_latency_us", "exec_time_us"}, r.keys()
assert r["period_us"] == 1000, r
assert 900 <= r["cycles"] <= 1100, r["cycles"]
for key in ("wake_latency_us", "exec_time_us"):
    s = r[key]
    assert set(s) == {"p50", "p99", "p999", "max"}, s
    assert 0 <= s["p50"] <= s["p99"] <= s["p999"] <= s["max"] + 1, s
bad = subprocess.run([bench, "executive", "--seconds", "-1"], capture_output=True, text=True)
assert bad.returncode == 2 and "handeye-bench executive: --seconds: " in bad.stderr and "usage:" in bad.stderr, bad
print("bench executive JSON: ok")
