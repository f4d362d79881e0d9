#!/usr/bin/env python3
"""The behaviours end to end in the sim, over DDS (loopback, a domain of
this test's own), with the real handeyed and the real clients:
- a reach before anything is learned fails with the reason;
- a small babble-train-reach-Stop-to-Fixate run of the experiment: the
  reaches end within tolerance, and the Stop-to-Fixate placements stop
  the arm and fixate the contact point; its detours, learning while
  reaching, and reaches on the hand tracker with no ball in the gripper;
- a conflicting reach during babbling is rejected, naming the owner, and
  stop cancels the babbling; every sample is on disk, whole;
- e-stop during a reach stops the arm at once, the reach fails, and
  nothing moves after the release;
- a learner swapped at run time and trained again;
- explore finds the table's ball and asks; confirm hands it on as a reach;
  grasp and release; look and track; the learned saccade map."""
import csv
import json
import re
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

bin_dir, source = sys.argv[1], sys.argv[2]
handeyed, handeye = f"{bin_dir}/handeyed", f"{bin_dir}/handeye"
domain = str(10 + (os.getpid() % 20) * 2)  # 10-49 (tests/CMakeLists.txt); the experiment's daemons use domain + 1
work = tempfile.mkdtemp(prefix="handeye-behaviours-test.")
xml = f"{source}/etc/cyclonedds.xml"
env = dict(os.environ, HANDEYE_DDS_CONFIG=xml, CYCLONEDDS_URI=f"file://{xml}")

with open(f"{source}/etc/experiment.yaml") as f:
    config = f.read()
config = (config.replace("plugin_path: []", f"plugin_path: [{bin_dir}/../lib/handeye/plugins]")
          .replace("world: worlds/babble.yaml", f"world: {source}/etc/worlds/babble.yaml")
          .replace("config: cyclonedds.xml", f"config: {xml}"))
assert f"world: {source}/etc/worlds/babble.yaml" in config and f"config: {xml}" in config
with open(f"{work}/handeyed.yaml", "w") as f:
    f.write(config)


def cli(*args, timeout=5.0):
    return subprocess.run([handeye, "--domain", domain, "--timeout", str(timeout), "--json", *args],
                          capture_output=True, text=True, env=env, timeout=600)


def replies(r):
    return [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]


def joints(seconds=0.3):
    r = subprocess.run([handeye, "--domain", domain, "--json", "watch", "--seconds", str(seconds)],
                       capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 0, r
    return [json.loads(line) for line in r.stdout.splitlines()]


log = []


def start():
    """A daemon on the configuration in work/handeyed.yaml, its output kept in log."""
    log.clear()
    d = subprocess.Popen([handeyed, "--config", f"{work}/handeyed.yaml", "--domain", domain,
                          "--state-dir", f"{work}/state"],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    threading.Thread(target=lambda: log.extend(d.stdout), daemon=True).start()
    time.sleep(1.5)
    return d


def restart(d, text):
    """Stops the daemon (it must exit 0, saving its models) and starts one on `text`."""
    d.send_signal(signal.SIGTERM)
    d.wait(timeout=60)
    assert d.returncode == 0, "".join(log)
    with open(f"{work}/handeyed.yaml", "w") as f:
        f.write(text)
    return start()


daemon = start()
try:
    # Nothing learned yet: the reach fails, saying why.
    r = cli("reach", "0.3", "0.05", "0.12")
    assert r.returncode == 1 and "forward network does not cover" in replies(r)[-1]["reason"], r

    # A small experiment: babbling, training, reaching, Stop-to-Fixate.
    r = subprocess.run([handeye, "--domain", domain, "experiment", "--out", f"{work}/exp", "--samples", "120", "--recognition", "20",
                        "--test", "20", "--iterations", "6000", "--trials", "3"],
                       capture_output=True, text=True, env=env, timeout=1500)
    assert r.returncode == 0, (r.stdout[-3000:], r.stderr)
    report = json.load(open(f"{work}/exp/report.json"))
    print(json.dumps(report, indent=1))
    for key in ("reverse", "forward", "reach", "stop_to_fixate", "self_recognition", "detour", "reach_learning",
                "hand"):
        assert key in report, key
    # Paper A's protocol (the default): the sample at each fixation alone.
    assert report["protocol"] == "paper", report["protocol"]
    assert report["babble"]["samples"] == report["babble"]["fixations"] == 120, report["babble"]
    assert report["training"]["train_samples"] == 100 and report["training"]["test_samples"] == 20, report
    reach = report["reach"]
    assert reach["trials"] == 3 and reach["fraction_within_10mm"] >= 2 / 3, reach
    # Self-recognition (eq. 8 at each movement's first view, from wherever
    # the head was): the reverse network, from the arm to visual space,
    # knows the hand seen from any head. 17 of 19 here once; in gaze space
    # with the head as an input it was about a third.
    sr = report["self_recognition"]
    assert sr["hand_seen"] >= 15 and sr["fraction"] >= 0.7, sr
    stf = report["stop_to_fixate"]
    assert stf["touched"] >= 2 and stf["succeeded"] >= 2, stf
    # Each touch went into its daemon's obstacle map (the state directory's
    # file): an estimate at the contact, on the bottle's surface (its side
    # 0.035 m from its axis, its top at 0.22 m).
    with open(f"{work}/exp/stop_to_fixate.csv") as f:
        rows = [l.split(",")[:10] for l in f.read().splitlines()[1:]]
    for row in rows:
        if row[3] != "1":
            continue
        with open(f"{work}/exp/stf/{row[0]}/state/obstacles") as f:
            est = [l.split() for l in f if l.startswith("estimate ")]
        assert len(est) == 1 and est[0][1] == "touch", (row, est)
        a = [float(v) for v in est[0][3:6]]
        contact = [float(v) for v in row[7:10]]
        assert max(abs(x - y) for x, y in zip(a, contact)) < 1e-6, (a, contact)
        axis = ((a[0] - float(row[1])) ** 2 + (a[1] - float(row[2])) ** 2) ** 0.5
        assert abs(max(axis - 0.035, a[2] - 0.22)) < 0.005, (row, est)
    # Detours: on these models, two trials past an invisible obstacle, with
    # detours and without (the baseline goes straight and stops at it).
    d = report["detour"]
    assert d["with_detour"]["trials"] == d["baseline"]["trials"] == 3, d
    assert d["baseline"]["success_fraction"] <= 1 / 3 and d["baseline"]["contacts_mean"] >= 2 / 3, d
    # (On 100 samples the networks are rough: two of three here, once; on
    # the paper's 300, 20 trials reach 85-95%: docs/architecture.md.)
    assert d["with_detour"]["success_fraction"] >= 1 / 3 - 1e-6, d  # the report has 6 digits
    assert d["with_detour"]["contacts_mean"] <= 4, d
    with open(f"{work}/exp/detour.csv") as f:
        rows = [l.split(",") for l in f.read().splitlines()[1:]]
    assert [r[1] for r in rows] == ["detour", "baseline"] * 3, rows
    assert any("detoured" in ",".join(r[14:]) for r in rows if r[1] == "detour"), rows
    # Learning while reaching: 12 reaches with the networks learning from
    # each view of the hand, then the same 12 targets without.
    rl = report["reach_learning"]
    assert rl["reaches"] == 12 and rl["window"] == 6, rl
    assert rl["learning"]["samples_learned"] >= 12 and rl["control"]["samples_learned"] == 0, rl
    with open(f"{work}/exp/reach_learning.csv") as f:
        rows = [l.split(",") for l in f.read().splitlines()[1:]]
    assert [r[1] for r in rows] == ["learning"] * 12 + ["control"] * 12, rows
    assert [r[2:5] for r in rows[:12]] == [r[2:5] for r in rows[12:]], "the same targets in both runs"
    assert all("samples learned" in ",".join(r[9:]) or "sample learned" in ",".join(r[9:])
               for r in rows[:12] if r[5] == "reached"), rows
    # The hand without a ball: the same 3 targets on the ball and on the
    # hand tracker's optical flow, each run ending every goal by its own
    # path (the ball's percept, or the tracker's outline). How often each
    # reaches is the experiment's 50 trials' to say (docs/architecture.md):
    # on these 100-sample networks the reverse network's prediction is at
    # times more than hand_radius_m off, in either mode.
    h = report["hand"]
    assert h["trials"] == 3 and h["time_scale"] == 1, h
    with open(f"{work}/exp/hand.csv") as f:
        rows = list(csv.reader(f))[1:]
    assert [r[1] for r in rows] == ["ball"] * 3 + ["flow"] * 3, rows
    assert [r[2:5] for r in rows[:3]] == [r[2:5] for r in rows[3:]], "the same targets in both runs"
    ball_only, flow_only = ("the hand is not in view", "not in the central area"), ("the hand tracker",)
    for r in rows:
        assert r[9].startswith("reach: "), r
        assert not any(k in r[9] for k in (flow_only if r[1] == "ball" else ball_only)), r
    for png in ("fig07_forward_rfs", "fig08_forward_error", "fig09_reverse_rfs", "fig10_11_test_error",
                "reach_error", "fig12_stop_to_fixate", "reach_learning"):
        assert os.path.getsize(f"{work}/exp/{png}.png") > 1000, png
    with open(f"{work}/exp/reach.csv") as f:
        rows = [l.split(",") for l in f.read().splitlines()[1:]]
    # A reach goal from the command-line client: accepted, then done. The
    # target is one the experiment reached (with 100 training samples a
    # trial may miss: the report's fraction above allows it), within the
    # experiment's 10 mm.
    best = min((r for r in rows if r[4] == "reached"), key=lambda r: float(r[5]), default=rows[0])
    target = best[1:4]
    r = cli("reach", *target, "--tolerance", "0.01", timeout=30)
    rs = replies(r)
    assert r.returncode == 0 and rs[0]["reply"] == "accepted" and rs[-1]["reply"] == "done", r
    assert "error" in rs[-1]["reason"] and "open loop" in rs[-1]["reason"], rs
    # What the arm cannot reach: a point 26 mm beyond the joint limits fails
    # saying so (at once, or after corrections a limit held), and the
    # workspace survey gives the hand's extent.
    r = cli("reach", "0.30", "-0.06", "0.04", timeout=30)
    rs = replies(r)
    print("beyond the limits:", rs[-1]["reason"])
    assert r.returncode == 1 and "outside the arm's reach" in rs[-1]["reason"], rs
    assert "at a limit" in rs[-1]["reason"], rs
    r = cli("workspace", timeout=30)
    rs = replies(r)
    print(rs[-1]["reason"])
    assert r.returncode == 0 and rs[-1]["reason"].startswith("workspace: x "), rs
    assert " poses (16 a joint over its limits)" in rs[-1]["reason"], rs

    # The rest in real time, on a daemon that starts from the models the
    # first one saved when it stopped.
    daemon = restart(daemon, re.sub(r"time_scale: [0-9.]+", "time_scale: 1.0", config))

    # Babbling owns the arm: a reach meanwhile is rejected with why; stop
    # ends the babbling.
    babble = subprocess.Popen([handeye, "--domain", domain, "--timeout", "30", "--json", "babble", "400"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    time.sleep(3)
    r = cli("reach", *target)
    assert r.returncode == 1, r
    assert "babble owns the arm" in replies(r)[-1]["reason"], r
    r = cli("stop")
    assert r.returncode == 0 and replies(r)[-1]["reply"] == "done", r
    out, _ = babble.communicate(timeout=30)
    assert babble.returncode == 1, out
    last = json.loads(out.splitlines()[-1])
    assert last["reply"] == "failed" and "stopped" in last["reason"], last
    # Every sample is on disk, whole: the header and 68-byte records.
    size = os.path.getsize(f"{work}/state/forward.samples")
    assert (size - 20) % 68 == 0 and (size - 20) // 68 >= 120, size

    # E-stop during a reach: the arm holds at once, the reach fails, and
    # nothing moves after the release.
    reach = subprocess.Popen([handeye, "--domain", domain, "--timeout", "30", "--json", "reach", *target],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    time.sleep(0.8)  # fixating (0.4 s), then the open loop's 2 s move
    moving = joints(0.3)
    assert any(abs(a - b) > 1e-6 for a, b in zip(moving[0]["command"], moving[-1]["command"])), moving
    assert cli("estop").returncode == 0
    out, _ = reach.communicate(timeout=30)
    final = json.loads(out.splitlines()[-1])
    assert final["reply"] == "failed" and "e-stop" in final["reason"], final
    held = joints(0.5)
    assert all(j["estopped"] for j in held[1:]), held
    for j in held[1:]:
        assert j["command"] == held[1]["command"], (held[1], j)
    assert cli("estop", "--release").returncode == 0
    after = joints(0.5)
    for j in after[1:]:
        assert not j["estopped"] and j["command"] == held[1]["command"], (held[1], j)

    # Swapping a network's learner at run time: the reverse network onto
    # issgpr, trained again from the stored samples; a plugin that does not
    # exist is refused by name and changes nothing.
    r = cli("learner", "set", "reverse", "nosuch", timeout=20)
    assert r.returncode == 1 and "nosuch" in replies(r)[-1]["reason"], r
    r = cli("learner", "set", "reverse", "issgpr", timeout=30)
    assert r.returncode == 0 and "issgpr" in replies(r)[-1]["reason"], r
    r = cli("status")
    assert "reverse learner issgpr" in json.loads(r.stdout)["components"], r.stdout
    r = cli("train", "reverse", "--iterations", "2000", "--test", "20", timeout=120)
    assert r.returncode == 0 and "reverse: 2000 iterations" in replies(r)[-1]["reason"], r
    r = cli("learner", "set", "reverse", "lwpr", timeout=30)
    assert r.returncode == 0, r
    r = cli("train", "reverse", "--iterations", "6000", "--test", "20", timeout=120)
    assert r.returncode == 0, r

    # Thesis B's pipeline on the default world (the orange ball on the
    # table): explore finds it, confirm hands it on as a reach, then grasp
    # and release. And the gaze on its own: look and track.
    daemon = restart(daemon, re.sub(r"time_scale: [0-9.]+", "time_scale: 2.0", config)
                     .replace(f"{source}/etc/worlds/babble.yaml", f"{source}/etc/worlds/default.yaml"))
    r = cli("confirm")
    assert r.returncode == 1 and "nothing to confirm" in replies(r)[-1]["reason"], r
    explore = subprocess.Popen([handeye, "--domain", domain, "--timeout", "60", "--json", "explore"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    question = None
    for line in explore.stdout:
        reply = json.loads(line)
        if "confirm or reject" in reply["reason"]:
            question = reply["reason"]
            break
    assert question is not None, "explore never asked"
    found = [float(v) for v in re.search(r"\(([-0-9.]+), ([-0-9.]+), ([-0-9.]+)\)", question).groups()]
    ball = (0.32, 0.05, 0.02)  # etc/worlds/default.yaml's target_ball
    assert sum((a - b) ** 2 for a, b in zip(found, ball)) ** 0.5 < 0.01, question
    r = cli("reach", *target)
    assert r.returncode == 1 and "explore owns the arm" in replies(r)[-1]["reason"], r
    r = cli("confirm", timeout=60)
    rs = replies(r)
    print("confirm:", [x["reason"] for x in rs])
    assert rs[0]["reason"] == "confirm: accepted by explore", rs
    assert any(x["reason"] == "reach: accepted by reach" for x in rs), rs
    assert rs[-1]["reason"].startswith("reach: ") and rs[-1]["reply"] in ("done", "failed"), rs
    out, _ = explore.communicate(timeout=30)
    assert explore.returncode == 0 and "confirmed" in out.splitlines()[-1], out
    before = joints(0.2)[-1]["command"]
    r = cli("grasp", timeout=30)
    assert r.returncode == 0 and replies(r)[-1]["reason"] == "grasp: grasped and lifted", r
    after = joints(0.2)[-1]["command"]
    assert abs(after[1] - before[1] - 0.2) < 1e-6 and after[0] == before[0], (before, after)
    r = cli("release", timeout=30)
    assert r.returncode == 0 and replies(r)[-1]["reason"] == "release: released", r
    r = cli("look", *[str(v) for v in ball], timeout=30)
    assert r.returncode == 1 and "beyond the head's pan/tilt range" in replies(r)[-1]["reason"], r
    r = cli("look", *target, timeout=30)
    assert r.returncode == 0 and replies(r)[-1]["reason"] == "look: fixated", r
    r = cli("track", "--for", "1.5", timeout=30)
    assert r.returncode == 0 and replies(r)[-1]["reason"] == "track: tracked for the time asked", r
    # The learned saccade map, from the client: progress per view, then
    # the map kept in the state directory (read back by the eye next start).
    r = cli("calibrate-saccades", timeout=30)
    rs = replies(r)
    print("calibrate-saccades:", rs[-1]["reason"])
    assert r.returncode == 0 and rs[-1]["reason"].startswith("calibrate saccades: learned from "), rs
    assert sum(1 for x in rs if x["reason"].startswith("calibrate saccades: view ")) >= 20, rs
    rms = float(re.search(r"rms ([0-9.]+) px", rs[-1]["reason"]).group(1))
    assert rms < 3, rs[-1]
    for _ in range(100):
        if os.path.exists(f"{work}/state/eye.saccades"):
            break
        time.sleep(0.05)
    with open(f"{work}/state/eye.saccades") as f:
        saved = f.read()
    assert saved.startswith("# handeye saccade map") and "outer 12 " in saved, saved
    r = subprocess.run([handeye, "calibrate-saccades", "--bogus"], capture_output=True, text=True, env=env)
    assert r.returncode == 2 and "handeye calibrate-saccades: The following argument was not expected: --bogus" in r.stderr, r
    assert "usage: handeye calibrate-saccades [OPTIONS]" in r.stderr, r
finally:
    daemon.send_signal(signal.SIGTERM)
    daemon.wait(timeout=60)
assert daemon.returncode == 0, "".join(log)
shutil.rmtree(work)
print("behaviours: experiment, conflicts, stop and e-stop, explore-confirm-reach-grasp, gaze, saccade map")
