#!/usr/bin/env python3
"""Faults against the real handeyed (sim, loopback DDS on a domain of this
test's own), each with the outcome the daemon must keep:
- a plugin that throws, fails or hangs in each lifecycle callback, or fails
  or stalls in its cycle: reported, isolated, the rest runs, SIGHUP
  recovers what failed at run time, SIGTERM still stops the daemon;
- the hardware failing mid-motion (a babble): the arm holds, the goal fails
  with the reason, the daemon runs on and SIGHUP brings the robot back;
- kill -9 while models are saved and samples appended, KILLS times: every
  model file loads and every sample file reads (a torn last record at most);
- a full disk (a small tmpfs state directory): the save fails with a clear
  message, the old model is intact, the daemon runs on;
- an unwritable state directory at start: a clear error, exit status 1.

  fault_injection_test.py BIN_DIR SOURCE_DIR [KILLS]
  (KILLS: else HANDEYE_FAULT_KILLS, else 100)"""
import json
import os
import random
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
import zlib

bin_dir, source = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
kills = int(sys.argv[3]) if len(sys.argv) > 3 else int(os.environ.get("HANDEYE_FAULT_KILLS", "40"))
handeyed, handeye, learn = f"{bin_dir}/handeyed", f"{bin_dir}/handeye", f"{bin_dir}/handeye-learn"
plugins = f"{bin_dir}/../lib/handeye/plugins"
test_plugins = f"{bin_dir}/../tests/plugins"
domain = str(150 + os.getpid() % 20)  # 150-169 (tests/CMakeLists.txt)
work = tempfile.mkdtemp(prefix="handeye-fault-test.")
xml = f"{source}/etc/cyclonedds.xml"
env = dict(os.environ, HANDEYE_DDS_CONFIG=xml, CYCLONEDDS_URI=f"file://{xml}")
results = {}


def cli(*args, timeout=5.0):
    return subprocess.run([handeye, "--domain", domain, "--timeout", str(timeout), "--json", *args],
                          capture_output=True, text=True, env=env, timeout=300)


def reply(r):
    lines = [json.loads(x) for x in r.stdout.splitlines() if x.startswith("{")]
    assert lines, r
    return lines[-1]


def status():
    r = cli("status", timeout=5)
    assert r.returncode == 0, r
    return json.loads(r.stdout)


def states():
    """component name -> lifecycle state, from the latched status
    ("name kind plugin version state[: why]")."""
    out = {}
    for line in status()["components"].splitlines():
        f = line.split()
        if len(f) >= 5:
            out[f[0]] = f[4].rstrip(":")
    return out


def joints(seconds=0.3):
    r = subprocess.run([handeye, "--domain", domain, "--json", "watch", "--seconds", str(seconds)],
                       capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 0, r
    return [json.loads(x) for x in r.stdout.splitlines()]


def wait_for(pred, seconds, what):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            if pred():
                return
        except AssertionError:
            pass
        time.sleep(0.1)
    raise AssertionError("timed out waiting for " + what)


class Daemon:
    started = []  # every one, so that a failing test leaves none running

    def __init__(self, config_text, name):
        self.dir = f"{work}/{name}"
        os.makedirs(self.dir, exist_ok=True)
        self.config = f"{self.dir}/handeyed.yaml"
        with open(self.config, "w") as f:
            f.write(config_text)
        self.log_path = f"{self.dir}/log"
        self.proc = None

    def start(self, ready=True):
        self.log = open(self.log_path, "a")
        self.proc = subprocess.Popen([handeyed, "--config", self.config, "--domain", domain],
                                     stdout=self.log, stderr=subprocess.STDOUT, env=env)
        Daemon.started.append(self.proc)
        if ready:
            wait_for(lambda: cli("status", timeout=0.5).returncode == 0, 20, "the daemon's status")
        return self

    def text(self):
        with open(self.log_path) as f:
            return f.read()

    def stop(self, timeout=60):
        self.proc.send_signal(signal.SIGTERM)
        rc = self.proc.wait(timeout=timeout)
        self.log.close()
        return rc

    def kill(self):
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=30)
        self.log.close()


def experiment_config(state_dir, extra_robot=""):
    with open(f"{source}/etc/experiment.yaml") as f:
        c = f.read()
    c = (c.replace("plugin_path: []", f"plugin_path: [{plugins}]")
         .replace("state_dir: /var/lib/handeye", f"state_dir: {state_dir}")
         .replace("world: worlds/babble.yaml", f"world: {source}/etc/worlds/babble.yaml" + extra_robot)
         .replace("config: cyclonedds.xml", f"config: {xml}")
         .replace("online: false", "online: true"))
    assert f"state_dir: {state_dir}" in c and "online: true" in c
    return c


try:
    # ---- A plugin that misbehaves in each lifecycle callback and its cycle.
    faults = {
        "throw_configure": "throw_configure: true",
        "hang_configure": "configure_sleep_s: 3600",
        "fail_configure": "fail_configure: true",
        "throw_activate": "throw_in: [activate]",
        "hang_activate": "hang_in: [activate]",
        "fail_activate": "fail_in: [activate]",
        "fail_cycle": "fail_after_updates: 300",
        "stall_cycle": "stall_after_updates: 300, stall_s: 0.25",
        "throw_deactivate": "throw_in: [deactivate]",
        "hang_deactivate": "hang_in: [deactivate]",
        "throw_cleanup": "throw_in: [cleanup]",
        "hang_cleanup": "hang_in: [cleanup]",
    }
    comps = "".join(f"  - name: {n}\n    plugin: test_behaviour\n    kind: behaviour\n    required: false\n"
                    f"    params: {{{p}}}\n" for n, p in faults.items())
    d = Daemon(f"""daemon:
  plugin_path: [{plugins}, {test_plugins}]
  state_dir: {work}/lifecycle/state
  transition_timeout_s: 1.0
  stats_period_s: 0
executive:
  period_s: 0.001
dds:
  config: {xml}
components:
  - name: arm
    plugin: mock_hardware
    kind: hardware
    params: {{joints: [J1], min_position: [-1], max_position: [1], max_velocity: [1]}}
  - name: hold
    plugin: hold
    kind: behaviour
{comps}""", "lifecycle").start()
    s = states()
    for n in ("throw_configure", "hang_configure", "fail_configure", "throw_activate", "hang_activate",
              "fail_activate"):
        assert s[n] in ("error", "unconfigured", "inactive"), (n, s)
    assert s["hold"] == "active" and s["arm"] == "active", s
    for n in ("throw_deactivate", "hang_deactivate", "throw_cleanup", "hang_cleanup", "stall_cycle"):
        assert s[n] == "active", (n, s)
    wait_for(lambda: states()["fail_cycle"] == "error", 10, "fail_cycle in error")
    # (A second of joint states: the first of them can come late on a loaded
    # machine, the watch's discovery beside other suites' daemons.)
    cycles = [j["cycle"] for j in joints(1.0)]
    assert cycles[-1] - cycles[0] > 300, ("the RT loop runs on", cycles[0], cycles[-1])
    assert states()["hold"] == "active"
    log = d.text()
    for needle in ("configure exploded", "asked to fail", "activate exploded", "asked to fail in activate",
                   "did not return within"):
        assert needle in log, (needle, log)
    # SIGHUP brings back what failed at run time.
    d.proc.send_signal(signal.SIGHUP)
    wait_for(lambda: states()["fail_cycle"] == "active", 10, "fail_cycle recovered by SIGHUP")
    # SIGTERM stops the daemon although callbacks throw and hang on the way down.
    t0 = time.monotonic()
    rc = d.stop(timeout=60)
    log = d.text()
    assert rc == 0, (rc, log)
    assert "deactivate exploded" in log and "cleanup exploded" in log, log
    results["lifecycle"] = f"12 faults, stop in {time.monotonic() - t0:.1f} s"

    # ---- Hardware failing mid-motion.
    d = Daemon(experiment_config(f"{work}/motion/state", "\n      fault_after_reads: 15000"), "motion").start()
    babble = subprocess.Popen([handeye, "--domain", domain, "--timeout", "10", "--json", "babble", "100"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    out, err = babble.communicate(timeout=120)
    assert babble.returncode == 1, (babble.returncode, out, err)
    last = json.loads(out.splitlines()[-1])
    assert last["reply"] == "failed" and "a component it depends on failed" in last["reason"], last
    # The goal ends in the cycle of the fault; the manager's side follows.
    wait_for(lambda: states()["robot"] == "error", 10, "the robot in error in the latched status")
    held = joints(0.5)
    assert held and all(j["command"] == held[0]["command"] for j in held), "the arm holds"
    r = cli("babble", "2")
    assert r.returncode == 1 and "no active behaviour takes it" in reply(r)["reason"], r
    d.proc.send_signal(signal.SIGHUP)
    wait_for(lambda: states()["robot"] == "active" and states()["babble"] == "active", 15,
             "the robot and babble back after SIGHUP")
    r = cli("babble", "1", timeout=10)
    assert r.returncode == 0, r
    assert d.stop() == 0
    results["mid-motion"] = "goal failed with the reason, arm held, recovered by SIGHUP"

    # ---- A goal whose replies come further apart than the client's --timeout.
    # The client follows it (it used to give up with exit 3, "no daemon", while
    # the goal ran). (A daemon of its own: the one above has a read budget.)
    d = Daemon(experiment_config(f"{work}/track/state"), "track").start()
    # (track: a progress reply every 1 s of executive time, 0.2 s here.)
    # (0.1 s also bounds discovery and the first reply: on a loaded machine
    # that can take longer, which is exit 3 and tried again. A try that sent
    # the command and had no reply says the goal may have started: it is
    # stopped, and a "gaze is busy" while it ends is tried again too.)
    for _ in range(20):
        t0 = time.monotonic()
        r = cli("track", "--for", "10", timeout=0.1)
        if r.returncode == 3:
            if "may have started it" in r.stderr:
                assert cli("stop", timeout=10).returncode == 0
            continue
        if r.returncode == 1 and "the gaze is busy" in r.stdout:
            time.sleep(0.2)
            continue
        break
    followed = time.monotonic() - t0
    assert r.returncode == 0 and reply(r)["reply"] == "done", r
    assert followed > 1.0, (followed, r)
    assert d.stop() == 0
    results["long goal"] = f"followed for {followed:.1f} s with --timeout 0.1"

    # ---- kill -9 while models are saved and samples appended.
    state = f"{work}/kill/state"
    d = Daemon(experiment_config(state), "kill")
    rng = random.Random(7)
    torn_tails = 0
    loads = 0

    def check_samples(path):
        with open(path, "rb") as f:
            b = f.read()
        assert b[:8] == b"HEYESMPL", path
        _, n_in, n_out = struct.unpack("<III", b[8:20])
        rs = (n_in + n_out) * 8 + 4
        off, good = 20, 0
        while off + rs <= len(b):
            rec = b[off:off + rs - 4]
            (crc,) = struct.unpack("<I", b[off + rs - 4:off + rs])
            if crc != zlib.crc32(rec):
                assert off + rs == len(b), f"{path}: a corrupt record before the last"
                return good, True
            good += 1
            off += rs
        return good, off != len(b)

    for i in range(kills):
        d.start()
        babble = subprocess.Popen([handeye, "--domain", domain, "--timeout", "5", "babble", "1000"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        saver = subprocess.Popen(["bash", "-c", f"while true; do {handeye} --domain {domain} save; done"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                                 start_new_session=True)
        time.sleep(rng.uniform(0.5, 2.5))
        d.kill()
        os.killpg(saver.pid, signal.SIGKILL)
        saver.wait()
        babble.kill()  # it would wait for the daemon's lease to end
        babble.wait(timeout=60)
        for net in ("forward", "reverse"):
            model = f"{state}/{net}.model"
            if os.path.exists(model):
                r = subprocess.run([learn, "info", model, "--plugin-path", plugins],
                                   capture_output=True, text=True)
                assert r.returncode == 0, (i, model, r.stdout, r.stderr)
                loads += 1
            samples = f"{state}/{net}.samples"
            if os.path.exists(samples):
                _, torn = check_samples(samples)
                torn_tails += torn
    d.start()
    assert "could not be loaded" not in d.text() and "starting from an empty model" not in d.text(), d.text()
    assert d.stop() == 0
    results["kill -9"] = f"{kills} kills, {loads} model files loaded, {torn_tails} torn sample tails cut"

    # ---- A full disk.
    full = f"{work}/full"
    os.makedirs(full)
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", full], check=True)
    try:
        shutil.copy(f"{state}/forward.model", f"{full}/forward.model")
        shutil.copy(f"{state}/reverse.model", f"{full}/reverse.model")
        with open(f"{full}/forward.model", "rb") as f:
            before = f.read()
        d = Daemon(experiment_config(full), "fulldisk").start()
        r = cli("babble", "2", timeout=10)
        assert r.returncode == 0, r
        fd = os.open(f"{full}/filler", os.O_WRONLY | os.O_CREAT)  # what is left of the disk
        try:
            while os.write(fd, b"\0" * 4096) > 0:
                pass
        except OSError:
            pass
        os.close(fd)
        r = cli("save", "forward", timeout=10)
        assert r.returncode == 1, r
        why = reply(r)["reason"]
        assert "No space left on device" in why and "forward" in why, why
        with open(f"{full}/forward.model", "rb") as f:
            assert f.read() == before, "the old model is intact"
        assert status()["state"] == "running"
        os.remove(f"{full}/filler")
        r = cli("save", "forward", timeout=10)
        assert r.returncode == 0, r
        assert d.stop() == 0
    finally:
        if d.proc.poll() is None:
            d.kill()
        subprocess.run(["umount", full])
    results["full disk"] = why

    # ---- An unwritable state directory at start.
    ro = f"{work}/ro"
    os.makedirs(ro)
    subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", ro], check=True)
    try:
        d = Daemon(experiment_config(ro), "readonly").start(ready=False)
        rc = d.proc.wait(timeout=30)
        d.log.close()
        log = d.text()
        assert rc == 1, (rc, log)
        assert f"state_dir {ro} is not writable" in log and "Read-only file system" in log, log
    finally:
        subprocess.run(["umount", ro])
    results["read-only state_dir"] = "exit 1: " + [x for x in log.splitlines() if "state_dir" in x][0]
finally:
    # A daemon left by a failed step (at SCHED_FIFO: it would slow every
    # test after this one) is killed.
    for p in Daemon.started:
        if p.poll() is None:
            p.kill()
            p.wait(timeout=30)
    if os.environ.get("HANDEYE_KEEP"):
        print("kept", work)
    else:
        shutil.rmtree(work, ignore_errors=True)

for k, v in results.items():
    print(f"{k}: {v}")
print("fault injection: ok")
