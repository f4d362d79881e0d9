#!/usr/bin/env python3
"""handeyed on an emulated servo controller (handeye-servo-emulator on a
pseudo-terminal), with the shipped robot configurations, as a user runs it:
- the arm comes up holding where it stands, and the joint states follow the
  controller's positions;
- the controller unplugged mid-run: the robot goes to the error state with
  the port and the reason in the latched status and in an event, the daemon
  and DDS run on; plugged back in, SIGHUP recovers it without a restart;
- with reconnect_s, it comes back by itself;
- handeye-servo probe and sweep on the emulated Maestro, sweep never past
  its range;
- `handeye move` moves joints through the hold behaviour and they arrive;
  the e-stop during a move holds them where they are, also after its release.

  servo_daemon_test.py BIN_DIR SOURCE_DIR"""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

bin_dir, source = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
handeyed, handeye = f"{bin_dir}/handeyed", f"{bin_dir}/handeye"
emulator = f"{bin_dir}/handeye-servo-emulator"
plugins = f"{bin_dir}/../lib/handeye/plugins"
domain = str(210 + os.getpid() % 20)  # 210-229 (tests/CMakeLists.txt)
work = tempfile.mkdtemp(prefix="handeye-servo-test.")
xml = f"{source}/etc/cyclonedds.xml"
env = dict(os.environ, HANDEYE_DDS_CONFIG=xml, CYCLONEDDS_URI=f"file://{xml}")
procs = []


def cli(*args, timeout=5.0):
    return subprocess.run([handeye, "--domain", domain, "--timeout", str(timeout), "--json", *args],
                          capture_output=True, text=True, env=env, timeout=120)


def components():
    r = cli("status", timeout=3)
    assert r.returncode == 0, r
    return {l.split()[0]: l for l in json.loads(r.stdout)["components"].splitlines() if l.strip()}


def state(name):
    return components()[name].split()[4].rstrip(":")


def wait_for(pred, seconds, what):
    end = time.monotonic() + seconds
    last = None
    while time.monotonic() < end:
        try:
            if pred():
                return
        except (AssertionError, KeyError, IndexError) as e:
            last = e
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what} ({last})")


def joints(seconds=0.3):
    r = subprocess.run([handeye, "--domain", domain, "--json", "watch", "--seconds", str(seconds)],
                       capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 0, r
    return [json.loads(x) for x in r.stdout.splitlines()]


def start_emulator(protocol, link, extra=()):
    # The emulated controller stands for a device with a processor of its
    # own: at SCHED_FIFO where permitted, so that the RT threads of other
    # tests' daemons on this 2-core machine cannot starve it into timeouts.
    rt = ["chrt", "-f", "90"] if os.geteuid() == 0 and shutil.which("chrt") else []
    p = subprocess.Popen([*rt, emulator, "--protocol", protocol, "--link", link, *extra],
                         stdout=subprocess.PIPE, text=True)
    procs.append(p)
    assert "on /dev/pts/" in p.stdout.readline()
    return p


def emulator_says(p, what):
    line = p.stdout.readline()
    assert what in line, line


def start_daemon(shipped, link, name, reconnect_s):
    with open(f"{source}/etc/{shipped}") as f:
        c = f.read()
    c = (c.replace("plugin_path: []", f"plugin_path: [{plugins}]")
         .replace("state_dir: /var/lib/handeye", f"state_dir: {work}/{name}-state")
         .replace("device: /dev/handeye-arm", f"device: {link}")
         .replace("reconnect_s: 2.0", f"reconnect_s: {reconnect_s}")
         .replace("priority: 80", "priority: 0").replace("cpu: 1", "cpu: -1")
         .replace("lock_memory: true", "lock_memory: false")
         # A loaded test machine starves the emulator and the device thread
         # at times: the stale and timeout checks are servo_test's.
         .replace("      on_fault: hold", "      stale_s: 3.0\n      max_timeouts: 20\n      on_fault: hold"))
    assert "stale_s: 3.0" in c
    c += f"\ndds:\n  config: {xml}\n"
    assert f"device: {link}" in c
    path = f"{work}/{name}.yaml"
    with open(path, "w") as f:
        f.write(c)
    log = open(f"{work}/{name}.log", "w")
    d = subprocess.Popen([handeyed, "--config", path, "--domain", domain], stdout=log,
                         stderr=subprocess.STDOUT, env=env)
    procs.append(d)
    wait_for(lambda: state("robot") == "active", 20, f"{name}: the robot active")
    return d, f"{work}/{name}.log"


def stop(p):
    p.send_signal(signal.SIGTERM)
    return p.wait(timeout=30)


try:
    # ---- SSC-32: up, unplugged, back by SIGHUP.
    link = f"{work}/ssc32"
    emu = start_emulator("ssc32", link, ["--input", "0"])
    d, log = start_daemon("robot-ssc32.yaml", link, "ssc32", 0)
    js = joints()
    assert js, "joint states flow"
    # The emulator starts every channel at 1500 us = 600 units: J2, J3 and
    # pan are inside Table I's limits and held there; J1 (max 535) and tilt
    # (min 651) are not, and are brought inside at their speed limits, not
    # snapped. Then every measured joint follows its command.
    unit = 0.0061087
    limits = {0: (430, 535, 482.5), 1: (430, 674, 458.6), 2: (372, 808, 808), 3: (453, 616, 534.5),
              4: (651, 698, 540)}
    first = js[0]
    assert abs(first["position"][1] - (600 - 458.6) * unit) < 0.01, first
    wait_for(lambda: all(abs(j["position"][i] - j["command"][i]) < 0.03 and
                         (lo - z) * unit - 1e-6 <= j["command"][i] <= (hi - z) * unit + 1e-6
                         for j in joints()[-1:] for i, (lo, hi, z) in limits.items()),
             10, "every joint inside its limits and where it is commanded")
    assert abs(joints()[-1]["position"][1] - (600 - 458.6) * unit) < 0.01, "J2 held where it stood"
    assert state("hold") == "active"

    ev = subprocess.Popen([handeye, "--domain", domain, "--json", "events", "--seconds", "8"],
                          stdout=subprocess.PIPE, text=True, env=env)
    time.sleep(1.0)  # the events reader matched
    emu.send_signal(signal.SIGUSR1)
    emulator_says(emu, "unplugged")
    wait_for(lambda: state("robot") == "error", 5, "the robot in error after the unplug")
    line = components()["robot"]
    assert link in line and "went away" in line, line
    assert state("hold") != "active", "its dependents stop with it"
    assert cli("status").returncode == 0, "the daemon and DDS run on"
    out, _ = ev.communicate(timeout=30)
    faults = [e for e in map(json.loads, out.splitlines()) if e["kind"] == "fault"]
    assert any(f["source"] == "robot" and "went away" in f["text"] for f in faults), out

    emu.send_signal(signal.SIGUSR1)
    emulator_says(emu, "plugged in")
    time.sleep(0.5)
    assert state("robot") == "error", "reconnect_s 0: nothing restarts by itself"
    d.send_signal(signal.SIGHUP)
    wait_for(lambda: state("robot") == "active", 10, "SIGHUP recovers the robot")
    wait_for(lambda: state("hold") == "active", 10, "and its dependents")
    assert joints(), "joint states again"

    # Commissioning: move one joint, then another two, through hold.
    r = cli("move", "J2=0.5", timeout=3)
    assert r.returncode == 0, r
    assert "move: arrived" in r.stdout, r.stdout
    assert abs(joints()[-1]["position"][1] - 0.5) < 0.03, joints()[-1]
    r = cli("move", "J1=0.1", "pan=-0.2", timeout=3)
    assert r.returncode == 0, r
    j = joints()[-1]
    assert abs(j["position"][0] - 0.1) < 0.03 and abs(j["position"][3] + 0.2) < 0.03, j
    assert abs(j["position"][1] - 0.5) < 0.03, "J2 is held where it was moved"
    r = cli("move", "J1=1.5")
    assert r.returncode == 1 and "J1=1.5 rad is outside its limits" in r.stdout, r

    # The e-stop during a move: the move ends, the joints hold where they
    # were, and stay there after the release.
    mover = subprocess.Popen([handeye, "--domain", domain, "--json", "move", "J2=-0.05"],
                             stdout=subprocess.PIPE, text=True, env=env)
    time.sleep(0.6)
    assert cli("estop").returncode == 0
    out, _ = mover.communicate(timeout=30)
    assert mover.returncode == 1 and "e-stop" in out, out
    held = joints()[-1]
    assert held["estopped"] and -0.05 + 0.05 < held["position"][1] < 0.5 - 0.05, held
    time.sleep(0.5)
    j = joints()[-1]
    assert abs(j["position"][1] - held["position"][1]) < 0.01, (held, j)
    assert cli("estop", "--release").returncode == 0
    time.sleep(0.5)
    j = joints()[-1]
    assert not j["estopped"] and abs(j["position"][1] - held["position"][1]) < 0.01, (held, j)

    # The emulator's touch input (A) pressed (the driver reads it: servo_test).
    emu.send_signal(signal.SIGUSR2)
    emulator_says(emu, "input 0 high")
    assert stop(d) == 0
    with open(log) as f:
        text = f.read()
    assert "robot: RT call failed:" in text and "went away" in text, text
    stop(emu)

    # ---- Maestro: unplugged, back by itself (reconnect_s).
    link = f"{work}/maestro"
    emu = start_emulator("maestro", link, ["--input", "6"])
    # handeye-servo probe: what it is and where every channel stands.
    r = subprocess.run([f"{bin_dir}/handeye-servo", "probe", link, "--protocol", "maestro", "--channels", "6",
                        "--json"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r
    p = json.loads(r.stdout)
    assert p["identity"] == "Maestro, error flags 0x0000" and p["positions_us"][:6] == [1500.0] * 6, p
    # handeye-servo sweep: small steps by key, never past the range given.
    r = subprocess.run([f"{bin_dir}/handeye-servo", "sweep", link, "--protocol", "maestro", "--channel", "2",
                        "--min", "1400", "--max", "1550", "--step", "20"], input="+++-+++++q",
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r
    assert "1540.00 us is the end of [1400.00, 1550.00]: not sent" in r.stdout, r.stdout
    assert "1560" not in r.stdout and r.stdout.rstrip().endswith("channel 2 ends at 1540.00 us"), r.stdout
    r = subprocess.run([f"{bin_dir}/handeye-servo", "probe", link, "--protocol", "maestro", "--channels", "3",
                        "--json"], capture_output=True, text=True, timeout=30)
    assert json.loads(r.stdout)["positions_us"] == [1500.0, 1500.0, 1540.0], r.stdout
    r = subprocess.run([f"{bin_dir}/handeye-servo", "probe", f"{work}/none"], capture_output=True, text=True)
    assert r.returncode == 1 and f"{work}/none: No such file or directory" in r.stderr, r
    d, log = start_daemon("robot-maestro.yaml", link, "maestro", 0.5)
    emu.send_signal(signal.SIGUSR1)
    emulator_says(emu, "unplugged")
    wait_for(lambda: state("robot") == "error", 5, "the robot in error after the unplug")
    time.sleep(1.5)  # a try or two while it is away (they fail and back off)
    emu.send_signal(signal.SIGUSR1)
    emulator_says(emu, "plugged in")
    wait_for(lambda: state("robot") == "active", 15, "reconnect_s brings the robot back")
    assert stop(d) == 0
    with open(log) as f:
        text = f.read()
    assert "robot: reconnect failed" in text and "robot: reconnected" in text, text
    stop(emu)
    print("servo_daemon_test: ok")
except BaseException:
    for name in ("ssc32", "maestro"):
        if os.path.exists(f"{work}/{name}.log"):
            with open(f"{work}/{name}.log") as f:
                print(f"--- {name}.log (last lines)\n" + "".join(f.readlines()[-25:]), file=sys.stderr)
    raise
finally:
    for p in procs:
        if p.poll() is None:
            p.kill()
    shutil.rmtree(work, ignore_errors=True)
