#!/usr/bin/env python3
"""handeye-bench vision prints the documented JSON object, with figures that
belong together (not a speed check: the machines are noisy)."""
import json
import subprocess
import sys

bench = sys.argv[1]
out = subprocess.run([bench, "vision", "--json", "--frames", "30"], check=True, capture_output=True, text=True).stdout
r = json.loads(out)
assert set(r) == {"frame_ms", "frame_without_circle_fit_ms", "hand_track_ms", "width", "height", "percepts",
                  "camera_image_ms", "camera_image_bytes"}, r
assert (r["width"], r["height"]) == (1024, 768), r
assert r["percepts"] >= 1, r  # the target ball is in view
# The camera topic's image: a JPEG of the frame, far smaller than its pixels.
assert 1000 < r["camera_image_bytes"] < 1024 * 768 * 3 // 4, r
for key in ("frame_ms", "frame_without_circle_fit_ms", "hand_track_ms", "camera_image_ms"):
    assert set(r[key]) == {"p50", "p99"}, r
    assert 0 < r[key]["p50"] <= r[key]["p99"], r
bad = subprocess.run([bench, "vision", "--frames", "0"], capture_output=True, text=True)
assert bad.returncode == 2 and "handeye-bench vision: --frames: " in bad.stderr and "usage:" in bad.stderr, bad
print("bench vision JSON: ok")
