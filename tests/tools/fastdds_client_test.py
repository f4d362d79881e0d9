#!/usr/bin/env python3
"""A Fast DDS 2.9 client (tests/interop/fastdds_client.cpp, types from
fastddsgen, the vendor's default resource limits) against the real handeyed
on the simulated robot, on loopback: the status, a goal with its progress, a
rejection with its reason, the e-stop (seen by the handeye CLI), and more
commands than Fast DDS's default 10 instances; and the same client with
-typeobject types, which Cyclone drops and the daemon tells of."""
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import shutil

bin_dir, source = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
handeyed, handeye, client = f"{bin_dir}/handeyed", f"{bin_dir}/handeye", f"{bin_dir}/fastdds_client"
domain = "230"  # tests/CMakeLists.txt
work = tempfile.mkdtemp(prefix="handeye-fastdds-test.")
xml = f"{source}/etc/cyclonedds.xml"
env = dict(os.environ, HANDEYE_DDS_CONFIG=xml, CYCLONEDDS_URI=f"file://{xml}")
with open(f"{work}/handeyed.yaml", "w") as f:
    f.write(f"""daemon:
  plugin_path: [{bin_dir}/../lib/handeye/plugins]
  state_dir: {work}/state
  stats_period_s: 0
executive:
  period_s: 0.001
dds:
  config: {xml}
components:
  - {{name: robot, plugin: sim, kind: hardware, params: {{world: {source}/etc/worlds/default.yaml}}}}
  - {{name: hold, plugin: hold, kind: behaviour}}
""")


def fast(*args):
    return subprocess.run([client, domain, *args], capture_output=True, text=True, env=env, timeout=90)


r = fast("status")
assert r.returncode == 3 and "no status" in r.stderr, r  # no daemon yet
daemon = subprocess.Popen([handeyed, "--config", f"{work}/handeyed.yaml", "--domain", domain],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
log = []
threading.Thread(target=lambda: log.extend(daemon.stdout), daemon=True).start()
try:
    time.sleep(1.0)
    r = fast("status")
    assert r.returncode == 0 and "status: handeyed 0.1.0 running, data model 9" in r.stdout, r
    r = fast("move", "J2", "0.3")
    assert r.returncode == 0, r
    lines = r.stdout.splitlines()
    assert lines[1].startswith("accepted: move") and lines[-1] == "done: move: arrived", r.stdout
    r = fast("reach", "5", "0", "0")
    assert r.returncode == 1 and "rejected: reach: the target is outside the workspace" in r.stdout, r
    r = fast("estop")
    assert r.returncode == 0 and "done: estop" in r.stdout, r
    w = subprocess.run([handeye, "--domain", domain, "--json", "watch", "--seconds", "0.3"],
                       capture_output=True, text=True, env=env, timeout=30)
    assert w.returncode == 0 and all(json.loads(l)["estopped"] for l in w.stdout.splitlines()[1:]), w
    r = fast("estop", "release")
    assert r.returncode == 0 and "done: estop released" in r.stdout, r
    # Past Fast DDS's default resource limits (10 instances): the command
    # and reply topics are keyless, one history for every request.
    r = fast("burst", "40")
    assert r.returncode == 0 and "burst: 40 of 40 answered" in r.stdout, r
    # With -typeobject types nothing arrives (Cyclone drops the client's
    # endpoints), and the daemon says which participant matches nothing.
    r = subprocess.run([f"{bin_dir}/fastdds_client_typeobject", domain, "status"], capture_output=True,
                       text=True, env=env, timeout=90)
    assert r.returncode == 3 and "no status" in r.stderr, r
    told = [l for l in log if "has been on the domain for 5 s with" in l]
    assert len(told) == 1 and "'fastdds_client'" in told[0] and "cannot hear the replies" in told[0] \
        and "-typeobject" in told[0], "".join(log)
    assert any("Invalid SubscriptionBuiltinTopicData" in l for l in log), "Cyclone's own word"
    print(told[0].strip())
finally:
    daemon.terminate()
    daemon.wait(timeout=30)
    shutil.rmtree(work, ignore_errors=True)
assert daemon.returncode == 0, "".join(log)
assert any("from client 'fastdds-" in l for l in log), "".join(log)
print("Fast DDS client: status, goal with progress, rejection, e-stop, 40 commands: ok")
