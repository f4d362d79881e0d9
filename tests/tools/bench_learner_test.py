#!/usr/bin/env python3
"""handeye-bench learner prints the documented JSON object; the replay it
times ends with the reference's receptive-field count (figures unchecked)."""
import json
import subprocess
import sys

out = subprocess.run([sys.argv[1], "learner", "--json", "--rounds", "1"],
                     check=True, capture_output=True, text=True).stdout
r = json.loads(out)["cross_a1"]
assert set(r) == {"updates_per_s", "predictions_per_s", "update_p99_us", "predict_p99_us",
                  "receptive_fields", "bytes_per_rf"}, r
assert r["receptive_fields"] == 46, r
assert r["updates_per_s"] > 0 and r["predictions_per_s"] > 0 and r["bytes_per_rf"] > 0, r
print("bench learner JSON: ok")
