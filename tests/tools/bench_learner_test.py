#!/usr/bin/env python3
"""handeye-bench learner prints the documented JSON object per data set; the
replays it times end where they must (the reference's receptive fields and
nMSE on cross A1; a model of every output on the hand-eye map). Speed is not
checked: the machines are noisy."""
import json
import subprocess
import sys

bench = sys.argv[1]
out = subprocess.run([bench, "learner", "--json", "--rounds", "1"],
                     check=True, capture_output=True, text=True).stdout
lines = [json.loads(line) for line in out.splitlines()]
assert [r["dataset"] for r in lines] == ["cross_A1", "handeye_6x3"], lines
for r in lines:
    assert set(r) == {"dataset", "learner", "updates_per_s", "predictions_per_s", "update_p99_us",
                      "predict_p99_us", "bytes_per_local_model", "local_models", "nmse"}, r
    assert r["learner"] == "lwpr", r
    assert r["updates_per_s"] > 0 and r["predictions_per_s"] > 0 and r["bytes_per_local_model"] > 0, r
    assert 0 < r["update_p99_us"] and 0 < r["predict_p99_us"], r
cross, handeye = lines
assert cross["local_models"] == [46], cross
assert abs(cross["nmse"][0] - 0.0311) < 0.0001, cross
assert len(handeye["local_models"]) == 3 and all(m > 10 for m in handeye["local_models"]), handeye
assert len(handeye["nmse"]) == 3 and all(0 < e < 0.5 for e in handeye["nmse"]), handeye

only = subprocess.run([bench, "learner", "--json", "--rounds", "1", "--dataset", "cross_A1"],
                      check=True, capture_output=True, text=True).stdout
assert len(only.splitlines()) == 1 and json.loads(only)["dataset"] == "cross_A1", only
bad = subprocess.run([bench, "learner", "--dataset", "nope"], capture_output=True, text=True)
assert bad.returncode == 2 and "unknown data set 'nope'" in bad.stderr, bad
bad = subprocess.run([bench, "learner", "--learner", "nosuch"], capture_output=True, text=True)
assert bad.returncode == 1 and "nosuch" in bad.stderr, bad
print("bench learner JSON: ok")
