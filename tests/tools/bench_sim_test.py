#!/usr/bin/env python3
"""handeye-bench sim prints the documented JSON object and writes the three
images with --png (figures are not checked: the machines are noisy)."""
import json
import os
import subprocess
import sys
import tempfile

bench = sys.argv[1]
with tempfile.TemporaryDirectory() as d:
    out = subprocess.run([bench, "sim", "--json", "--frames", "10", "--png", d],
                         check=True, capture_output=True, text=True).stdout
    r = json.loads(out)
    for key in ("render_ms", "render_head_moving_ms", "contact_query_us"):
        assert set(r[key]) == {"p50", "p99"}, r
        assert 0 < r[key]["p50"] <= r[key]["p99"], r
    assert (r["width"], r["height"]) == (1024, 768), r
    assert r["objects_in_query"] == 10 and r["query_hits"] > 0, r
    for name in ("sim_left.png", "sim_right.png", "sim_depth.png"):
        path = os.path.join(d, name)
        assert os.path.getsize(path) > 1000, path
        with open(path, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n", path
print("bench sim JSON and images: ok")
