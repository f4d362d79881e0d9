#!/usr/bin/env python3
"""Every `handeye` command the README shows, run as written against handeyed
on the shipped configuration (etc/handeyed.yaml: the simulated robot at real
time), with a state directory of the test's own and a domain of its own.

The README's first block (the client's commands) runs as written and each
must end as its comment says. The second block is a session (babble 350,
train, reaches) that takes the experiment's minutes: each of its commands is
sent and must be taken by the daemon on its merits (never refused by the
configuration, "no active behaviour takes it"), then the session is stopped.
"""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

bin_dir, source = sys.argv[1], sys.argv[2]
domain = "9"  # tests/CMakeLists.txt
work = tempfile.mkdtemp(prefix="handeye-readme-test.")
xml = f"{source}/etc/cyclonedds.xml"
env = dict(os.environ, HANDEYE_DDS_CONFIG=xml, CYCLONEDDS_URI=f"file://{xml}", HANDEYE_DDS_DOMAIN=domain)

# The README's sh blocks, and in them the handeye client's lines.
readme = open(f"{source}/README.md").read()
blocks = re.findall(r"```sh\n(.*?)```", readme, re.S)
client_blocks = []
for b in blocks:
    lines = [l.split("#")[0].strip() for l in b.splitlines()]
    cmds = [l for l in lines if l.startswith("build/bin/handeye ")]
    if cmds:
        client_blocks.append(cmds)
assert len(client_blocks) >= 2, client_blocks
first, session = client_blocks[0], client_blocks[1]
assert "build/bin/handeye move J2=0.3 pan=-0.1" in first, first


def run(line, timeout=120):
    args = line.split()[1:]
    return subprocess.run([f"{bin_dir}/handeye", "--timeout", "10", *args], capture_output=True, text=True,
                          env=env, cwd=work, timeout=timeout)


# What each of the first block's commands must do on a fresh state
# directory: exit 0, or exit 1 with a reply that is the daemon's answer on
# the merits (the networks are not trained yet).
untrained = ("no model yet", "babble and train first", "does not cover the target")
expect_failure = {"build/bin/handeye --json reach 0.3 0.1 0.05": untrained}

daemon = subprocess.Popen([f"{bin_dir}/handeyed", "--config", f"{source}/etc/handeyed.yaml",
                           "--state-dir", f"{work}/state", "--domain", domain],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
daemon_log = []
reader = threading.Thread(target=lambda: daemon_log.extend(daemon.stdout), daemon=True)
reader.start()
results = []
try:
    # Up when its status answers (the eye and the networks take a moment).
    deadline = time.monotonic() + 120
    while True:
        r = run("build/bin/handeye --json status")
        if r.returncode == 0 and "behaviour hold" in json.loads(r.stdout)["components"]:
            break
        assert time.monotonic() < deadline and daemon.poll() is None, (r, "".join(daemon_log))
        time.sleep(0.5)

    for line in first:
        r = run(line)
        results.append((line, r.returncode))
        out = r.stdout + r.stderr
        assert "no active behaviour takes it" not in out, (line, out)
        if line in expect_failure:
            assert r.returncode == 1 and any(w in out for w in expect_failure[line]), (line, r)
        else:
            assert r.returncode == 0, (line, r, "".join(daemon_log[-30:]))
        if line.endswith("camera --out view.jpg"):
            with open(f"{work}/view.jpg", "rb") as f:
                assert f.read(2) == b"\xff\xd8"
        if line.endswith("handeye estop"):
            # The README's own next step: `estop --release` ends it.
            r = run("build/bin/handeye estop --release")
            assert r.returncode == 0, r
        if line.endswith("move J2=0.3 pan=-0.1"):
            assert "move: arrived" in out, out
            js = json.loads(run("build/bin/handeye --json watch --seconds 0.3").stdout.splitlines()[-1])
            assert abs(js["position"][1] - 0.3) < 0.03 and abs(js["position"][3] + 0.1) < 0.03, js

    # The session: each command is taken (accepted, or refused by the
    # behaviour for what it knows), and stopped where it would run on.
    for line in session:
        args = line.split()[1:]
        p = subprocess.Popen([f"{bin_dir}/handeye", "--json", "--timeout", "10", *args], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=env, cwd=work)
        try:
            out, err = p.communicate(timeout=8)
        except subprocess.TimeoutExpired:
            # Running (babble 350 takes minutes at real time): stop it.
            s = run("build/bin/handeye stop")
            assert s.returncode == 0, s
            out, err = p.communicate(timeout=60)
        replies = [json.loads(l) for l in out.splitlines() if l.startswith("{")]
        results.append((line, p.returncode))
        assert p.returncode in (0, 1), (line, p.returncode, out, err)
        assert replies, (line, out, err)
        assert all("no active behaviour takes it" not in r.get("reason", "") for r in replies), (line, replies)
finally:
    daemon.send_signal(signal.SIGTERM)
    try:
        daemon.wait(timeout=60)
    except subprocess.TimeoutExpired:
        daemon.kill()
    reader.join(timeout=10)
    shutil.rmtree(work, ignore_errors=True)
assert daemon.returncode == 0, "".join(daemon_log)
for line, rc in results:
    print(f"exit {rc}: {line}")
print("README commands on the shipped configuration: ok")
