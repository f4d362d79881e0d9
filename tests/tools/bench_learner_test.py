#!/usr/bin/env python3
"""handeye-bench learner prints the documented JSON object; the replay it
times ends with the reference's receptive-field count (figures unchecked)."""
import json
import subprocess
import sys

out = subprocess.run([sys.argv[1], "learner", "--json", "--rounds", "1"],
                     check=True, capture_output=True, text=True).stdout
r = json.loads(out)
assert set(r) == {"dataset", "learner", "updates_per_s", "predictions_per_s", "update_p99_us",
                  "predict_p99_us", "bytes_per_local_model", "local_models", "nmse"}, r
assert (r["dataset"], r["learner"]) == ("cross_A1", "lwpr"), r
assert r["local_models"] == [46], r
assert abs(r["nmse"][0] - 0.0311) < 0.0001, r
assert r["updates_per_s"] > 0 and r["predictions_per_s"] > 0 and r["bytes_per_local_model"] > 0, r
print("bench learner JSON: ok")
