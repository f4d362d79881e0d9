#!/usr/bin/env python3
"""handeye-view in a real browser: handeyed on the simulated robot (the eye
and the gaze), handeye-view serving its page on loopback, and Debian's
chromium driven headless by puppeteer-core (tests/browser/view_test.mjs,
installed by tools/setup under BUILD/browser). The page loads, its image is
not blank and changes as the head moves, its joints follow the daemon's, a
click on the ball makes the head look at it, and its E-STOP shows in the
daemon's latched status. Also: the viewer refuses a bad request by name, and
the daemon draws images only while the viewer's page asks for them."""
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

bin_dir, source, build = sys.argv[1], sys.argv[2], sys.argv[3]
domain = "8"  # tests/CMakeLists.txt: this test's own
work = tempfile.mkdtemp(prefix="handeye-view-test.")
xml = f"{source}/etc/cyclonedds.xml"
env = dict(os.environ, HANDEYE_DDS_CONFIG=xml, CYCLONEDDS_URI=f"file://{xml}")
browser_dir = f"{build}/browser"
for need in ("/usr/bin/chromium", f"{browser_dir}/node_modules/puppeteer-core/package.json"):
    assert os.path.exists(need), f"{need} is missing: run tools/setup (it installs chromium and puppeteer-core)"

with open(f"{work}/handeyed.yaml", "w") as f:
    f.write(f"""daemon:
  plugin_path: [{bin_dir}/../lib/handeye/plugins]
  state_dir: {work}/state
  stats_period_s: 1
executive:
  period_s: 0.001
dds:
  domain: {domain}
  config: {xml}
components:
  - name: robot
    plugin: sim
    kind: hardware
    params: {{world: {source}/etc/worlds/default.yaml}}
  - name: eye
    plugin: eye
    kind: vision
  - name: gaze
    plugin: gaze
    kind: behaviour
""")
with socket.socket() as s:
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
url = f"http://127.0.0.1:{port}/"

daemon = subprocess.Popen([f"{bin_dir}/handeyed", "--config", f"{work}/handeyed.yaml"], env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
viewer = None
try:
    for _ in range(100):
        r = subprocess.run([f"{bin_dir}/handeye", "--domain", domain, "--timeout", "0.5", "status"],
                           capture_output=True, text=True, env=env)
        if r.returncode == 0:
            break
    assert r.returncode == 0, r
    # A port in use is refused by name; a bad option is usage.
    r = subprocess.run([f"{bin_dir}/handeye-view", "--port", "0"], capture_output=True, text=True, env=env)
    assert r.returncode == 2 and "--port: Value 0 not in range 1 to 65535" in r.stderr, r
    viewer = subprocess.Popen([f"{bin_dir}/handeye-view", "--domain", domain, "--port", str(port)], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    line = viewer.stdout.readline()
    assert line.startswith(f"handeye-view: {url}"), line
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        busy = s.getsockname()[1]
        s.listen()
        r = subprocess.run([f"{bin_dir}/handeye-view", "--domain", domain, "--port", str(busy)],
                           capture_output=True, text=True, env=env, timeout=30)
        assert r.returncode == 1 and f"cannot listen on 127.0.0.1:{busy}" in r.stderr, r

    def post(body):
        req = urllib.request.Request(url + "command", data=body.encode(), method="POST")
        try:
            with urllib.request.urlopen(req, timeout=10) as resp:
                return resp.status, json.loads(resp.read())
        except urllib.error.HTTPError as e:
            return e.code, json.loads(e.read())

    # No image until the page (here: this request) asks: then the daemon
    # draws, and the viewer has one.
    for _ in range(100):
        try:
            with urllib.request.urlopen(url + "camera.jpg", timeout=5) as resp:
                jpeg = resp.read()
                break
        except urllib.error.HTTPError as e:
            assert e.code == 503 and b"no image yet" in e.read(), e
            time.sleep(0.1)
    assert jpeg[:2] == b"\xff\xd8", jpeg[:10]
    assert post("not json") == (400, {"outcome": "bad request", "reason": "the body is not JSON"})
    code, a = post('{"kind": "teleport"}')
    assert code == 400 and a["reason"] == "unknown command 'teleport'", a
    code, a = post('{"kind": "reach", "u": 5, "v": 5}')
    assert code == 400 and "no 3-D point there" in a["reason"], a
    code, a = post('{"kind": "babble", "count": 0}')
    assert code == 400 and "count must be" in a["reason"], a

    # A click to reach a percept outside the central area: the eye looks at
    # it first, then the reach goes to the 3-D point the eye then has (this
    # daemon runs no reach behaviour: the reach itself is refused, by name).
    def state():
        with urllib.request.urlopen(url + "state.json", timeout=5) as resp:
            return json.loads(resp.read())
    ball, looks = None, []
    for away in ([0.32, 0.05, 0.30], [0.50, 0.20, 0.02], [0.45, 0.05, 0.02], [0.40, 0.20, 0.15]):
        code, a = post(json.dumps({"kind": "look", "target": away}))
        looks.append(a)
        if a["outcome"] != "done":
            continue
        for _ in range(20):
            items = (state()["percepts"] or {}).get("items", [])
            ball = next((p for p in items if p["colour"] == 0), None)
            if ball and ball["area"] != "central":
                break
            time.sleep(0.1)
        if ball and ball["area"] != "central":
            break
    assert ball and ball["area"] != "central" and ball["position_root"] is None, (ball, looks)
    for _ in range(30):  # the view's image from the head's new pose (its rays are the image's)
        with urllib.request.urlopen(url + "camera.jpg", timeout=5):
            pass
        head = state()["image"]["head"]
        if max(abs(a - b) for a, b in zip(head, state()["percepts"]["head"])) < 0.005:
            break
        time.sleep(0.1)
    # The ball where the percepts now have it: the one read above may be of
    # an earlier frame, from a head still on its way (a busy machine).
    items = (state()["percepts"] or {}).get("items", [])
    ball = next((p for p in items if p["colour"] == 0), ball)
    assert ball["area"] != "central" and ball["position_root"] is None, ball
    code, a = post(json.dumps({"kind": "reach", "u": ball["u"], "v": ball["v"]}))
    assert a.get("from") == "looked at first, then the fixated percept's 3-D position", a
    assert a["outcome"] == "rejected" and "reach: no active behaviour takes it" in a["reason"], a
    assert abs(a["target"][0] - 0.32) < 0.02 and abs(a["target"][1] - 0.05) < 0.02, a  # the ball's centre
    ball = next(p for p in state()["percepts"]["items"] if p["colour"] == 0)
    assert ball["area"] == "central", ball
    print("view: reach on a percept outside the central area looked first, then aimed at", a["target"])
    code, a = post(json.dumps({"kind": "look", "target": away}))  # away again, for the browser's click
    assert a["outcome"] == "done", a

    # The browser.
    shutil.copy(f"{source}/tests/browser/view_test.mjs", f"{browser_dir}/view_test.mjs")
    shot = f"{work}/view.png"
    r = subprocess.run(["node", f"{browser_dir}/view_test.mjs", url, f"{bin_dir}/handeye", domain, shot],
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r
    measured = json.loads(r.stdout.strip().splitlines()[-1])
    print("browser:", measured)
    assert os.path.getsize(shot) > 10000
    shutil.copy(shot, f"{build}/view.png")  # the last run's screenshot, to look at
    # The page is closed: within 5 s the viewer drops its camera reader, and
    # the daemon stops drawing (its stats line counts images each second).
    time.sleep(10)
finally:
    if viewer is not None:
        viewer.send_signal(signal.SIGTERM)
        viewer.wait(timeout=30)
    daemon.send_signal(signal.SIGTERM)
    out, _ = daemon.communicate(timeout=30)
    shutil.rmtree(work, ignore_errors=True)
assert viewer.returncode == 0, viewer.stdout.read()
assert daemon.returncode == 0, out
counts = [int(l.split(" images")[0].rsplit(", ", 1)[1]) for l in out.splitlines() if " images" in l and "cycles" in l]
assert len(counts) >= 4 and counts[-1] > 0, counts
assert counts[-1] == counts[-3], f"images still drawn after the page closed: {counts}"
print("view: page, image, joints, look on a click, e-stop; images only while watched:", counts[-1])
