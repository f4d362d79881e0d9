#!/usr/bin/env python3
"""handeye-bench behaviours runs the shipped behaviours' goals to their end
and prints the documented JSON: a row per RT task of the shipped
configuration and the whole cycle, with figures that belong together (not
a speed check: the machines are noisy)."""
import json
import subprocess
import sys

bench = sys.argv[1]
out = subprocess.run([bench, "behaviours", "--json", "--babble", "2", "--time-scale", "5"],
                     check=True, capture_output=True, text=True, timeout=300).stdout
r = json.loads(out)
assert set(r) == {"period_us", "babble_movements", "time_scale", "wall_s", "completed", "overruns",
                  "tasks"}, r
assert r["completed"] is True and r["babble_movements"] == 2 and r["period_us"] == 200, r
names = [t["name"] for t in r["tasks"]]
assert names == ["hardware_read", "goals", "babble", "reach", "gaze", "explore", "grasp", "stop_to_fixate",
                 "limiter_write", "whole cycle"], names
for t in r["tasks"]:
    assert t["runs"] > 1000, t
    assert 0 <= t["p50_us"] <= t["p99_us"] <= t["max_us"] + 1, t
    assert abs(t["p99_share_of_period"] - t["p99_us"] / r["period_us"]) < 1e-3, t
bad = subprocess.run([bench, "behaviours", "--babble", "0"], capture_output=True, text=True)
assert bad.returncode == 2 and "handeye-bench behaviours: --babble: " in bad.stderr and "usage:" in bad.stderr, bad
print("bench behaviours JSON: ok")
