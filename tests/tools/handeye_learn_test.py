#!/usr/bin/env python3
"""handeye-learn end to end: the real binary loads the lwpr plugin, replays the
reference's cross runs from CSV files, and its predictions match the
reference library's; errors name the file, line and key; models are never
torn."""
import csv
import json
import os
import subprocess
import sys
import tempfile

learn, plugins, data = sys.argv[1], sys.argv[2], sys.argv[3]
tmp = tempfile.mkdtemp(prefix="handeye-learn-test.")


def run(*args, ok=True):
    r = subprocess.run([learn, *args, "--plugin-path", plugins], capture_output=True, text=True)
    if ok and r.returncode != 0:
        sys.exit(f"handeye-learn {' '.join(args)} failed ({r.returncode}):\n{r.stderr}")
    return r


def path(name):
    return os.path.join(tmp, name)


def rows(file):
    with open(file, newline="") as f:
        return list(csv.DictReader(f))


def write(name, text):
    with open(path(name), "w") as f:
        f.write(text)
    return path(name)


def train(params, model, *extra, ok=True):
    return run("train", "--learner", "lwpr", "--params", params, "--data", f"{data}/cross_train.csv",
               "--inputs", "x1,x2", "--outputs", "y_noisy", "--save", model, *extra, ok=ok)


def worst_relative(pred_file, ref_file, pred_key, ref_key):
    worst = 0.0
    for p, q in zip(rows(pred_file), rows(ref_file), strict=True):
        a, b = float(p[pred_key]), float(q[ref_key])
        worst = max(worst, abs(a - b) / max(abs(b), 1e-300))
    return worst


a1 = write("a1.yaml", "init_D: 50\ninit_alpha: 250\nw_gen: 0.2\n")
a2 = write("a2.yaml", "init_D: 25\ninit_alpha: 250\nw_gen: 0.2\ndiag_only: false\nmeta: true\nmeta_rate: 250\n")

# The reference's own presentation order: the same receptive fields and
# predictions as the reference library (README: 46 and 37 RFs).
for name, params, rfs in (("A1", a1, 46), ("A2", a2, 37)):
    model = path(f"{name}.lwpr")
    out = json.loads(train(params, model, "--order", f"{data}/cross_order.csv", "--json").stdout)
    assert out["local_models"] == [rfs] and out["updates"] == 10000, out
    pred = path(f"{name}_pred.csv")
    run("predict", "--model", model, "--data", f"{data}/cross_test_grid.csv", "--out", pred)
    assert list(rows(pred)[0]) == ["x1", "x2", "y_noisy_pred", "y_noisy_conf"], rows(pred)[0]
    ref = f"{data}/cross_{name}_grid_pred.csv"
    assert worst_relative(pred, ref, "y_noisy_pred", "yp") < 1e-9, name
    assert worst_relative(pred, ref, "y_noisy_conf", "conf") < 1e-9, name

# info: the learner, the names, the samples and the parameters under Table II's names.
info = run("info", path("A2.lwpr")).stdout
for line in ("learner: lwpr", "samples: 10000", "local models per output: [37]", "inputs: [x1, x2]",
             "outputs: [y_noisy]", "diag_only: false", "meta: true", "init_D: [25, 0, 0, 25]"):
    assert line in info, (line, info)
j = json.loads(run("info", path("A1.lwpr"), "--json").stdout)
assert j["inputs"] == ["x1", "x2"] and j["outputs"] == ["y_noisy"] and j["local_models"] == [46], j

# The reference library's XML model: read by its extension, predicting the
# reference's grid to the six decimals the file keeps.
pred = path("xml_pred.csv")
run("predict", "--model", f"{data}/cross_A1_model.xml", "--data", f"{data}/cross_test_grid.csv", "--out", pred,
    "--inputs", "x1,x2")
worst = max(abs(float(p["y0_pred"]) - float(q["yp"]))
            for p, q in zip(rows(pred), rows(f"{data}/cross_A1_grid_pred.csv"), strict=True))
assert worst < 5e-6, worst

# Another learner by name; predict and info find it by its file.
gp = write("gp.yaml", "features: 200\nlengthscales: 0.2\nsignal: 0.5\nnoise: 0.1\n")
out = json.loads(run("train", "--learner", "issgpr", "--params", gp, "--data", f"{data}/cross_train.csv",
                     "--inputs", "x1,x2", "--outputs", "y_noisy", "--save", path("gp.model"), "--json").stdout)
assert out["local_models"] == [201] and out["nmse"][0] < 0.2, out
assert "learner: issgpr" in run("info", path("gp.model")).stdout
pred = path("gp_pred.csv")
run("predict", "--model", path("gp.model"), "--data", f"{data}/cross_test_grid.csv", "--out", pred)
grid = rows(f"{data}/cross_test_grid.csv")
mean = sum(float(g["y_true"]) for g in grid) / len(grid)
se = sum((float(p["y_noisy_pred"]) - float(g["y_true"])) ** 2 for p, g in zip(rows(pred), grid, strict=True))
var = sum((float(g["y_true"]) - mean) ** 2 for g in grid)
assert se / var < 0.1, se / var

# Saved as .xml, the A1 replay is the reference library's own XML file but for
# the name and the model-level input statistics (lines 4-11), which this LWPR
# does not keep.
train(a1, path("A1.xml"), "--order", f"{data}/cross_order.csv")
ours = open(path("A1.xml")).read().splitlines()
theirs = open(f"{data}/cross_A1_model.xml").read().splitlines()
assert len(ours) == len(theirs), (len(ours), len(theirs))
differ = [i + 1 for i, (a, b) in enumerate(zip(ours, theirs)) if a != b and not 3 <= i <= 10 and i != 1]
assert not differ, differ[:5]
assert "local models per output: [46]" in run("info", path("A1.xml")).stdout

# Shuffled epochs are reproducible by seed.
for name, seed in (("s1a", "7"), ("s1b", "7"), ("s2", "8")):
    train(a1, path(f"{name}.lwpr"), "--epochs", "3", "--seed", seed)
same = open(path("s1a.lwpr"), "rb").read() == open(path("s1b.lwpr"), "rb").read()
differ = open(path("s1a.lwpr"), "rb").read() != open(path("s2.lwpr"), "rb").read()
assert same and differ, (same, differ)

# norm_in: range divides by each column's range over the training data.
train(a1, path("range.lwpr"), "--set", "norm_in=range", "--epochs", "1")
norm = [line for line in run("info", path("range.lwpr")).stdout.splitlines() if line.startswith("norm_in:")]
values = [float(v) for v in norm[0].split("[")[1].rstrip("]").split(",")]
assert len(values) == 2 and all(1.9 < v <= 2.0 for v in values), norm

# Errors: named by file and line or by the option, exit 1; bad usage exit 2.
bad = write("bad.yaml", "init_D: 50\nw_gen: 0.2\nbogus: 3\n")
r = train(bad, path("x.lwpr"), ok=False)
assert r.returncode == 1 and f"{bad}:3: params.bogus: unknown key" in r.stderr, r.stderr
r = train(a1, path("x.lwpr"), "--set", "kernel=box", ok=False)
assert r.returncode == 1 and "params.kernel: expected gaussian or bisquare, got 'box'" in r.stderr, r.stderr
r = train(a1, path("x.lwpr"), "--set", "init_D=[1, 2, 3]", ok=False)
assert r.returncode == 1 and "init_D: expected 1, 2 or 4 values for 2 inputs, got 3" in r.stderr, r.stderr
r = run("train", "--learner", "lwpr", "--params", a1, "--data", f"{data}/cross_train.csv", "--inputs", "x1,x9",
        "--outputs", "y_noisy", "--save", path("x.lwpr"), ok=False)
assert r.returncode == 1 and "cross_train.csv: no column 'x9'" in r.stderr, r.stderr
r = run("train", "--learner", "nosuch", "--data", f"{data}/cross_train.csv", "--inputs", "x1",
        "--outputs", "y_noisy", "--save", path("x.lwpr"), ok=False)
assert r.returncode == 1 and "nosuch" in r.stderr, r.stderr
assert not os.path.exists(path("x.lwpr"))
r = run("train", "--learner", "lwpr", ok=False)
assert r.returncode == 2 and "usage:" in r.stderr, r.stderr
r = run("predict", "--model", path("A1.lwpr"), "--data", f"{data}/cross_order.csv", "--out", path("p.csv"),
        ok=False)
assert r.returncode == 1 and "no column 'x1'" in r.stderr, r.stderr

# A corrupted model is refused by name; a save that cannot be done says where.
blob = bytearray(open(path("A1.lwpr"), "rb").read())
blob[len(blob) // 2] ^= 0x10
open(path("corrupt.lwpr"), "wb").write(bytes(blob))
r = run("info", path("corrupt.lwpr"), ok=False)
assert r.returncode == 1 and "checksum mismatch" in r.stderr, r.stderr
r = train(a1, path("nodir/A1.lwpr"), "--epochs", "1", ok=False)
assert r.returncode == 1 and "nodir/A1.lwpr" in r.stderr, r.stderr
print("handeye-learn: ok")
