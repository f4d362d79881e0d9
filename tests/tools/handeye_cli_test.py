#!/usr/bin/env python3
"""DDS end to end: the real handeyed on the simulated robot and the real
handeye client as separate processes, on loopback only (the shipped
etc/cyclonedds.xml), on a domain id of this test's own."""
import json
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
domain = str(50 + (os.getpid() % 20) * 2)  # 50-89 (tests/CMakeLists.txt)
other_domain = str(int(domain) + 1)
work = tempfile.mkdtemp(prefix="handeye-cli-test.")
xml = f"{source}/etc/cyclonedds.xml"
env = dict(os.environ, HANDEYE_DDS_CONFIG=xml, CYCLONEDDS_URI=f"file://{xml}")

config = f"""daemon:
  plugin_path: [{bin_dir}/../lib/handeye/plugins]
  state_dir: {work}/state
  stats_period_s: 0
executive:
  period_s: 0.001
dds:
  domain: 0
  config: {xml}
components:
  - name: robot
    plugin: sim
    kind: hardware
    params: {{world: {source}/etc/worlds/default.yaml}}
  - name: hold
    plugin: hold
    kind: behaviour
  - name: eye
    plugin: eye
    kind: vision
"""
with open(f"{work}/handeyed.yaml", "w") as f:
    f.write(config)
# An obstacle map from an earlier run, in the state directory.
os.makedirs(f"{work}/state", exist_ok=True)
with open(f"{work}/state/obstacles", "w") as f:
    f.write("format 1\nestimate touch 2 0.27 0.05 0.1 0.27 0.05 0.15 0.04 100 200\n")


def cli(*args, timeout=3.0):
    return subprocess.run([handeye, "--domain", domain, "--timeout", str(timeout), *args],
                          capture_output=True, text=True, env=env, timeout=60)


def joints(seconds=0.3):
    r = cli("--json", "watch", "--seconds", str(seconds))
    assert r.returncode == 0, r
    return [json.loads(line) for line in r.stdout.splitlines()]


# Help on the program and on each of its commands, without a daemon; each
# usage error names the command and the option, and ends with the usage line.
r = subprocess.run([handeye, "--help"], capture_output=True, text=True, env=env)
assert r.returncode == 0 and r.stdout.startswith("handeye: "), r
commands = [l.split()[0] for l in r.stdout.split("\nCommands:\n")[1].split("\n\n")[0].splitlines()]
assert {"status", "watch", "reach", "babble", "workspace", "experiment"} <= set(commands), commands
for c in commands:
    h = subprocess.run([handeye, c, "--help"], capture_output=True, text=True, env=env)
    usage_line = "usage: handeye-experiment" if c == "experiment" else f"usage: handeye {c}"
    assert h.returncode == 0 and usage_line in h.stdout, (c, h)
for args, said in ((("babble", "3", "--seed", "0"), "handeye babble: --seed: '0' is not a whole number"),
                   (("reach", "x", "0", "0"), "handeye reach: x: 'x' is not a number"),
                   (("--timeout", "-2", "status"), "--timeout: '-2' is not a number greater than 0"),
                   (("move", "J2"), "handeye move: joints: 'J2' is not NAME=RAD"),
                   (("learner", "swap"), "handeye learner: unknown command 'swap'"),
                   (("--domain", "300", "status"), "--domain: '300' is not a whole number in [0, 232]")):
    r = subprocess.run([handeye, *args], capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 2 and said in r.stderr and "usage: handeye" in r.stderr, (args, r)

# No daemon yet: exit 3, promptly.
t0 = time.monotonic()
r = cli("status", timeout=0.5)
assert r.returncode == 3 and "no daemon answered" in r.stderr, r
r = cli("reach", "0.3", "0", "0.05", timeout=0.5)
assert r.returncode == 3, r
assert time.monotonic() - t0 < 10

daemon = subprocess.Popen([handeyed, "--config", f"{work}/handeyed.yaml", "--domain", domain],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
# Its output read as it comes, as the journal would: a pipe left full would
# block the daemon's logging (it logs every command).
daemon_log = []
reader = threading.Thread(target=lambda: daemon_log.extend(daemon.stdout), daemon=True)
reader.start()
try:
    time.sleep(1.0)  # the daemon has published its status before this client exists
    # A late joiner gets the latched status.
    r = cli("--json", "status")
    assert r.returncode == 0, r
    s = json.loads(r.stdout)
    assert s["state"] == "running" and s["data_model_version"] == 9, s
    assert "robot hardware sim" in s["components"] and "hold behaviour hold" in s["components"], s
    # --domain wins over HANDEYE_DDS_DOMAIN, and another domain sees nothing.
    r = subprocess.run([handeye, "--domain", other_domain, "--timeout", "0.5", "status"], capture_output=True,
                       text=True, env=dict(env, HANDEYE_DDS_DOMAIN=domain))
    assert r.returncode == 3, r
    r = subprocess.run([handeye, "--timeout", "2", "status"], capture_output=True, text=True,
                       env=dict(env, HANDEYE_DDS_DOMAIN=domain))
    assert r.returncode == 0, r

    # What the eye sees, frame by frame: the default world's target ball.
    r = cli("--json", "percepts", "--seconds", "1.5")
    assert r.returncode == 0, r
    frames = [json.loads(line) for line in r.stdout.splitlines()]
    assert len(frames) >= 3, r.stdout
    assert all(a["frame"] < b["frame"] for a, b in zip(frames, frames[1:])), frames
    seen = [p for f in frames for p in f["percepts"]]
    assert seen and all(p["area"] in ("central", "inner", "outer", "outside") for p in seen), frames
    assert any(p["colour"] == 0 for p in seen), seen
    assert all(len(f["head"]) == 2 for f in frames), frames
    r = cli("percepts", "--seconds", "0.5")
    assert r.returncode == 0 and "frame " in r.stdout and "colour 0 at (" in r.stdout, r

    before = joints()
    assert before and len(before[-1]["position"]) == 5, before
    # Malformed and out-of-range goals are rejected with the reason, and the
    # arm does not move; a well-formed one is rejected because no behaviour
    # here takes it (this daemon runs hold only).
    for args, reason in ((("reach", "nan", "0", "0.05"), "not finite"),
                         (("reach", "inf", "0", "0.05"), "not finite"),
                         (("reach", "5", "0", "0"), "outside the workspace"),
                         (("reach", "0.3", "0.1", "0.05", "--tolerance", "-1"), "tolerance"),
                         (("reach", "0.3", "0.1", "0.05"), "reach: no active behaviour takes it"),
                         (("babble", "350"), "babble: no active behaviour takes it"),
                         (("babble", "350", "--fixations-only", "--seed", "7"),
                          "babble: no active behaviour takes it"),
                         (("explore",), "explore: no active behaviour takes it")):
        r = cli("--json", *args)
        assert r.returncode == 1, (args, r)
        reply = json.loads(r.stdout)
        assert reply["reply"] == "rejected" and reason in reply["reason"], (args, reply)
    after = joints()
    for a, b in zip(before[-1]["position"], after[-1]["position"]):
        assert abs(a - b) < 0.0125, (before[-1], after[-1])  # two encoder units (0.35 deg each)
    # Bad usage: exit 2, nothing sent.
    for args in (("reach", "1", "2"), ("reach", "x", "0", "0"), ("babble", "0"),
                 ("babble", "3", "--seed", "0"), ("babble", "3", "--seed"), ("babble", "3", "--fast"),
                 ("frobnicate",)):
        r = cli(*args)
        assert r.returncode == 2 and "usage:" in r.stderr, (args, r)

    # A burst of commands: every one gets exactly one reply, and the RT
    # thread goes on (the joint states' cycle counter keeps its pace). The
    # daemon keeps nothing per request: its memory is what it was (a request
    # used to cost ~3 KB for the daemon's lifetime, +30 MB here).
    def rss_kb():
        with open(f"/proc/{daemon.pid}/status") as f:
            return int(next(l for l in f if l.startswith("VmRSS:")).split()[1])
    r = subprocess.run([f"{bin_dir}/dds_flood", domain, xml, "2000"], capture_output=True, text=True,
                       timeout=120, env=env)  # warm-up: Cyclone's own buffers
    assert "sent 2000 replies" in r.stdout, r
    rss_before = rss_kb()
    r = subprocess.run([f"{bin_dir}/dds_flood", domain, xml, "10000"], capture_output=True, text=True,
                       timeout=120, env=env)
    assert r.returncode == 0 and "sent 10000 replies 10000 duplicates 0" in r.stdout, r
    rss_after = rss_kb()
    assert rss_after - rss_before < 8 * 1024, (rss_before, rss_after)
    a = joints(0.5)
    span = a[-1]["cycle"] - a[0]["cycle"]
    assert span > 300, a  # about 500 cycles of 1 ms in 0.5 s
    # Goals through the RT thread (stop), 2000 at once: every one answered.
    r = subprocess.run([f"{bin_dir}/dds_flood", domain, xml, "2000", "stop"], capture_output=True,
                       text=True, timeout=120, env=env)
    assert r.returncode == 0 and "sent 2000 replies 2000 duplicates 0" in r.stdout, r
    print(f"memory over 10,000 requests: {rss_before} kB -> {rss_after} kB")

    # Component changes go to the manager thread: reload a plugin from disk,
    # save the networks' models; failures say why.
    r = cli("--json", "reload", "robot", timeout=10)
    assert r.returncode == 0 and json.loads(r.stdout)["reply"] == "done", r
    assert joints(0.3), "the robot runs again after its reload"
    r = cli("--json", "reload", "nosuch")
    assert r.returncode == 1 and "no component named 'nosuch'" in json.loads(r.stdout)["reason"], r
    r = cli("--json", "save")
    assert r.returncode == 0 and "no networks" in json.loads(r.stdout)["reason"], r

    # The obstacle map: read from the state directory at start, latched on
    # its topic, listed; cleared on command, in the file too.
    r = cli("obstacles")
    assert r.returncode == 0 and r.stdout.startswith("1: touch, 2 contacts: capsule (0.270, 0.050, 0.100)-(0.270, 0.050, 0.150) m, radius 0.040 m"), r
    r = cli("--json", "obstacles")
    m = json.loads(r.stdout)
    assert r.returncode == 0 and len(m["estimates"]) == 1 and m["estimates"][0]["contacts"] == 2, r
    assert cli("obstacles", "--bogus").returncode == 2
    r = cli("--json", "obstacles", "--clear", timeout=10)
    assert r.returncode == 0 and json.loads(r.stdout)["reason"] == "obstacles clear: 1 estimate(s) cleared", r
    r = cli("obstacles")
    assert r.returncode == 0 and r.stdout == "no obstacles known\n", r
    with open(f"{work}/state/obstacles") as f:
        assert "estimate" not in f.read().replace("# estimate", "")

    # The eye's view on the camera topic: drawn while this reader is matched,
    # 5 images a second (dds.image_rate_hz's default), the last in the file.
    r = cli("--json", "camera", "--out", f"{work}/view.jpg", "--frames", "4", timeout=5)
    assert r.returncode == 0, r
    imgs = [json.loads(l) for l in r.stdout.splitlines()]
    assert len(imgs) == 4 and all(i["width"] == 1024 and i["height"] == 768 and i["encoding"] == "jpeg" for i in imgs), imgs
    assert all(b["frame"] > a["frame"] for a, b in zip(imgs, imgs[1:])), imgs
    # The sim's camera gives 20 frames a second: one image in about four.
    assert all(b["frame"] - a["frame"] >= 3 for a, b in zip(imgs, imgs[1:])), imgs
    with open(f"{work}/view.jpg", "rb") as f:
        jpeg = f.read()
    assert len(jpeg) == imgs[-1]["bytes"] and jpeg[:2] == b"\xff\xd8" and jpeg[-2:] == b"\xff\xd9", len(jpeg)
    assert cli("camera", "--frames", "0").returncode == 2

    # E-stop and its release, seen in the joint states.
    assert cli("estop").returncode == 0
    assert all(j["estopped"] for j in joints(0.2)[1:])
    assert cli("estop", "--release").returncode == 0
    assert not joints(0.2)[-1]["estopped"]
finally:
    daemon.send_signal(signal.SIGTERM)
    daemon.wait(timeout=30)
    reader.join(timeout=10)
    out = "".join(daemon_log)
    shutil.rmtree(work, ignore_errors=True)
assert daemon.returncode == 0, out
assert "dds: domain " + domain in out, out
# Each command is logged with its client (unauthenticated here), and a flood
# is counted, not logged line by line.
assert "dds: reach request " in out and "(unauthenticated: no dds.security)" in out, out
assert "more command(s) in the last second, not logged one by one" in out, out
assert len(out.splitlines()) < 2000, len(out.splitlines())
assert "obstacles: 1 estimate(s) from " in out and "obstacles: cleared 1 estimate(s), by cli-" in out, out
# After the daemon: no daemon answers again.
assert cli("status", timeout=0.5).returncode == 3

# A torn or bad map's file: the daemon says which line is wrong, keeps the
# file aside (never overwritten) and starts with an empty map.
first_work, work = work, tempfile.mkdtemp(prefix="handeye-cli-test.")
os.makedirs(f"{work}/state")
with open(f"{work}/handeyed.yaml", "w") as f:
    f.write(config.replace(first_work, work))
bad = "format 1\nestimate touch 2 0.27 0.05 0.1 0.27 0.05\n"
with open(f"{work}/state/obstacles", "w") as f:
    f.write(bad)
daemon = subprocess.Popen([handeyed, "--config", f"{work}/handeyed.yaml", "--domain", domain],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
try:
    r = cli("obstacles", timeout=10)
    assert r.returncode == 0 and r.stdout == "no obstacles known\n", r
    with open(f"{work}/state/obstacles.bad") as f:
        assert f.read() == bad
finally:
    daemon.send_signal(signal.SIGTERM)
    out = daemon.communicate(timeout=30)[0]
    shutil.rmtree(work, ignore_errors=True)
assert daemon.returncode == 0, out
assert f"obstacles: {work}/state/obstacles:2: estimate: needs KIND" in out and "obstacles.bad" in out, out
print("handeye CLI over DDS: ok")
