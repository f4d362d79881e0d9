#!/usr/bin/env python3
"""handeye-bench servo --json: four rows (SSC-32 and Maestro at 9600 and
115200 baud) whose line time follows the baud and the bytes, whose default
rate is within what the line carries, and the RT thread's share.
Usage: bench_servo_test.py BENCH"""
import json
import subprocess
import sys

out = subprocess.run([sys.argv[1], "servo", "--json", "--rounds", "20"], check=True,
                     capture_output=True, text=True, timeout=120).stdout
r = json.loads(out)
rows = {(x["protocol"], x["baud"]): x for x in r["servo"]}
assert set(rows) == {("ssc32", 9600), ("ssc32", 115200), ("maestro", 9600), ("maestro", 115200)}, rows
for (proto, baud), x in rows.items():
    line_ms = 1000.0 * (x["bytes_out"] + x["bytes_in"]) * 10 / baud
    assert abs(x["line_ms"] - line_ms) < 1e-2, x
    assert abs(x["max_rate_hz"] - 1000.0 / line_ms) < 0.2, x
    assert 0 < x["default_rate_hz"] <= min(50.0, 0.8 * x["max_rate_hz"]) + 0.1, x  # printed to 0.1
    assert x["pty_write_us_p50"] > 0 and x["pty_query_us_p50"] > 0, x
# The ASCII protocol spends more bytes than the binary one on the same move.
assert rows[("ssc32", 9600)]["bytes_out"] > rows[("maestro", 9600)]["bytes_out"], rows
assert 0 < r["rt_read_write_ns_p50"] <= r["rt_read_write_ns_p99"], r
print("bench servo:", out.strip())
