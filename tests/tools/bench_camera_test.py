#!/usr/bin/env python3
"""handeye-bench camera --json: every stage measured (positive times at
1024 x 768), a whole grab of the component at least its rectification.
Usage: bench_camera_test.py BENCH"""
import json
import subprocess
import sys

out = subprocess.run([sys.argv[1], "camera", "--json", "--frames", "6"], check=True,
                     capture_output=True, text=True, timeout=300).stdout
r = json.loads(out)
assert (r["width"], r["height"], r["frames"]) == (1024, 768, 6), r
for k in ("decode_pair_ms", "rectify_pair_ms", "depth_bm_ms", "depth_sgbm_ms", "grab_ms", "eye_frame_ms"):
    assert r[k] > 0, (k, r)
assert r["grab_ms"] >= 0.5 * r["rectify_pair_ms"], r
assert r["budget_ms"] == 50.0, r
print("bench camera:", out.strip())
