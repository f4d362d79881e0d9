#!/usr/bin/env python3
"""handeyed and its clients on two hosts, without leaving this machine: two
network namespaces of this test's own joined by a veth pair (private
addresses inside them only), the daemon in one, the clients in the other.
Nothing is sent on any other interface; the namespaces go at the end.

1. The LAN profiles, plain: multicast discovery (etc/cyclonedds-lan.xml)
   and unicast peers (etc/cyclonedds-lan-unicast.xml); a plain capture on
   the veth shows the reply texts (so the secure capture's check means
   something).
2. DDS Security (handeye-security's CA, governance and identities):
   - an operator's status, reach, move and e-stop work, and the daemon
     logs each command with the operator's authenticated identity;
   - an observer sees the latched status and the joint states, but its
     command never leaves it (exit 1 with the reason) and never reaches
     the daemon;
   - no identity, or a certificate from another CA: nothing is seen
     (exit 3); an expired certificate is refused at once (exit 1, saying so);
   - a capture on the veth holds none of the reply texts in plain form.
"""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

bin_dir, source = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
handeyed, handeye = f"{bin_dir}/handeyed", f"{bin_dir}/handeye"
security = f"{source}/tools/security/handeye-security"
if os.geteuid() != 0 or shutil.which("ip") is None or shutil.which("tcpdump") is None:
    print("remote DDS test: needs root, ip and tcpdump (tools/setup installs them)")
    sys.exit(77)

tag = str(os.getpid() % 100000)
ns_d, ns_c = f"he-d{tag}", f"he-c{tag}"
if_d, if_c = f"hed{tag}", f"hec{tag}"
addr_d, addr_c = "10.213.0.1", "10.213.0.2"
domain = "7"  # the namespaces are private: no other test can see it
work = tempfile.mkdtemp(prefix="handeye-remote-test.")
lan = f"{source}/etc/cyclonedds-lan.xml"
unicast = f"{source}/etc/cyclonedds-lan-unicast.xml"


def sh(*args, check=True):
    return subprocess.run(args, capture_output=True, text=True, check=check)


def make_hosts():
    for ns in (ns_d, ns_c):
        sh("ip", "netns", "add", ns)
    sh("ip", "link", "add", if_d, "netns", ns_d, "type", "veth", "peer", "name", if_c, "netns", ns_c)
    for ns, dev, a in ((ns_d, if_d, addr_d), (ns_c, if_c, addr_c)):
        sh("ip", "-n", ns, "addr", "add", f"{a}/24", "dev", dev)
        sh("ip", "-n", ns, "link", "set", dev, "up", "multicast", "on")
        sh("ip", "-n", ns, "link", "set", "lo", "up")
        sh("ip", "-n", ns, "route", "add", "224.0.0.0/4", "dev", dev)


children = []  # the daemons and captures: none outlives the test


def remove_hosts():
    for p in children:
        if p.poll() is None:
            p.kill()
            p.wait(timeout=30)
    for ns in (ns_d, ns_c):
        sh("ip", "netns", "del", ns, check=False)


def env_for(profile, interface, peer):
    e = dict(os.environ, HANDEYE_DDS_CONFIG=profile, CYCLONEDDS_URI=f"file://{profile}",
             HANDEYE_DDS_INTERFACE=interface, HANDEYE_DDS_PEER=peer)
    e.pop("HANDEYE_DDS_IDENTITY", None)
    return e


def cli(profile, *args, timeout=8.0, identity=None):
    """The handeye CLI on the client's host."""
    env = env_for(profile, if_c, addr_d)
    pre = ["--identity", identity] if identity else []
    return subprocess.run(["ip", "netns", "exec", ns_c, handeye, "--domain", domain, "--timeout",
                           str(timeout), *pre, *args], capture_output=True, text=True, env=env,
                          timeout=120)


with open(f"{source}/etc/experiment.yaml") as f:
    base_config = f.read()
base_config = (base_config.replace("plugin_path: []", f"plugin_path: [{bin_dir}/../lib/handeye/plugins]")
               .replace("world: worlds/babble.yaml", f"world: {source}/etc/worlds/babble.yaml")
               # No SCHED_FIFO: the test shares the machine with others.
               .replace("priority: 80", "priority: 0"))
assert f"world: {source}/etc/worlds/babble.yaml" in base_config and "priority: 0" in base_config


class Daemon:
    """handeyed on the daemon's host, with `profile` and optionally security."""

    def __init__(self, profile, secure=False):
        text = base_config.replace("config: cyclonedds.xml", f"config: {profile}")
        assert f"config: {profile}" in text
        if secure:
            text = text.replace(f"config: {profile}",
                                f"config: {profile}\n  security: {{dir: {work}/sec, identity: handeyed}}")
        path = f"{work}/handeyed-{'secure' if secure else 'plain'}.yaml"
        with open(path, "w") as f:
            f.write(text)
        self.log = []
        self.p = subprocess.Popen(["ip", "netns", "exec", ns_d, handeyed, "--config", path, "--domain",
                                   domain, "--state-dir", f"{work}/state"],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                  env=env_for(profile, if_d, addr_c))
        children.append(self.p)
        threading.Thread(target=lambda: self.log.extend(self.p.stdout), daemon=True).start()
        time.sleep(1.5)

    def text(self):
        return "".join(self.log)

    def stop(self):
        self.p.send_signal(signal.SIGTERM)
        self.p.wait(timeout=60)
        time.sleep(0.2)
        assert self.p.returncode == 0, self.text()


class Capture:
    """tcpdump on the client's end of the veth, into a file."""

    def __init__(self, name):
        self.path = f"{work}/{name}.pcap"
        self.p = subprocess.Popen(["ip", "netns", "exec", ns_c, "tcpdump", "-i", if_c, "--immediate-mode", "-U", "-s", "0",
                                   "-w", self.path], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        children.append(self.p)
        time.sleep(1.0)

    def stop(self):
        time.sleep(0.5)
        self.p.send_signal(signal.SIGINT)
        _, err = self.p.communicate(timeout=30)
        with open(self.path, "rb") as f:
            data = f.read()
        return data, err.decode(errors="replace")


def http(port, path, body=None):
    """A GET (or a POST of `body`) to the view on the client's host: (status, bytes)."""
    code = ("import sys, urllib.request, urllib.error\n"
            "req = urllib.request.Request(sys.argv[1], data=sys.argv[2].encode() or None)\n"
            "try:\n"
            "    with urllib.request.urlopen(req, timeout=10) as r: s, b = r.status, r.read()\n"
            "except urllib.error.HTTPError as e: s, b = e.code, e.read()\n"
            "sys.stdout.buffer.write(str(s).encode() + b' ' + b)\n")
    r = subprocess.run(["ip", "netns", "exec", ns_c, sys.executable, "-c", code, f"http://127.0.0.1:{port}/{path}",
                        (body or b"").decode()], capture_output=True, timeout=60)
    assert r.returncode == 0, r
    status, _, data = r.stdout.partition(b" ")
    return int(status), data


def replies(r):
    return [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]


try:
    make_hosts()
    # The hosts reach each other over the veth, and only over it.
    r = sh("ip", "netns", "exec", ns_c, "ping", "-c", "1", "-W", "2", addr_d, check=False)
    assert r.returncode == 0 or shutil.which("ping") is None, r

    # 1. Plain, multicast discovery, with a capture.
    d = Daemon(lan)
    try:
        cap = Capture("plain")
        r = cli(lan, "--json", "status")
        assert r.returncode == 0, (r, d.text())
        s = json.loads(r.stdout)
        assert s["state"] == "running" and s["data_model_version"] == 9, s
        r = cli(lan, "--json", "home", timeout=10)
        assert r.returncode == 0, (r, d.text())
        plain_reasons = [x["reason"] for x in replies(r)]
        assert replies(r)[-1]["reply"] == "done", r
        data, err = cap.stop()
        hits = [t for t in plain_reasons if t.encode() in data]
        assert hits, ("a plain capture shows the reply texts", plain_reasons, len(data), err)
        # Without the interface named, the profile refuses to start (Cyclone
        # says which variable is missing).
        env = env_for(lan, if_c, addr_d)
        del env["HANDEYE_DDS_INTERFACE"]
        r = subprocess.run(["ip", "netns", "exec", ns_c, handeye, "--domain", domain, "--timeout", "2",
                            "status"], capture_output=True, text=True, env=env, timeout=60)
        assert r.returncode != 0, r
        assert "from client" in d.text() and "unauthenticated" in d.text(), d.text()
    finally:
        d.stop()
    print(f"plain, multicast: status and home ok; the plain capture shows {len(hits)} reply text(s)")

    # 1b. Plain, unicast peers (no multicast on the wire).
    d = Daemon(unicast)
    try:
        r = cli(unicast, "--json", "status")
        assert r.returncode == 0, (r, d.text())
        assert json.loads(r.stdout)["state"] == "running"
    finally:
        d.stop()
    print("plain, unicast peers: status ok")

    # 2. DDS Security.
    sec, other = f"{work}/sec", f"{work}/other"
    for args in (("init", sec), ("identity", sec, "handeyed", "--role", "daemon"),
                 ("identity", sec, "alice", "--role", "operator"),
                 ("identity", sec, "bob", "--role", "observer"),
                 ("identity", sec, "old", "--role", "operator", "--not-before", "20250101000000Z",
                  "--days", "1"),
                 ("init", other), ("identity", other, "mallory", "--role", "operator")):
        r = subprocess.run([security, *args], capture_output=True, text=True)
        assert r.returncode == 0, (args, r)
    # Bad input to the tool: named.
    r = subprocess.run([security, "identity", sec, "x,y", "--role", "operator"], capture_output=True, text=True)
    assert r.returncode != 0 and "x,y" in r.stderr, r
    r = subprocess.run([security, "identity", sec, "carol", "--role", "admin"], capture_output=True, text=True)
    assert r.returncode != 0 and "admin" in r.stderr, r

    d = Daemon(lan, secure=True)
    try:
        cap = Capture("secure")
        t0 = time.monotonic()
        r = cli(lan, "--json", "status", identity=f"{sec}/alice", timeout=15)
        assert r.returncode == 0, (r, d.text())
        print(f"secure: the operator's status in {time.monotonic() - t0:.1f} s (handshake included)")
        assert json.loads(r.stdout)["state"] == "running"
        r = cli(lan, "--json", "home", identity=f"{sec}/alice", timeout=15)
        assert r.returncode == 0 and replies(r)[-1]["reply"] == "done", (r, d.text())
        texts = [x["reason"] for x in replies(r)]
        # A reach before anything is learned: accepted or refused, always
        # with its reason, over the secure link.
        r = cli(lan, "--json", "reach", "0.3", "0.05", "0.12", identity=f"{sec}/alice", timeout=15)
        assert replies(r) and replies(r)[-1]["reply"] in ("failed", "rejected", "done"), (r, d.text())
        assert replies(r)[-1]["reason"], r
        texts += [x["reason"] for x in replies(r)]
        r = cli(lan, "--json", "estop", identity=f"{sec}/alice", timeout=15)
        assert r.returncode == 0, (r, d.text())
        texts += [x["reason"] for x in replies(r)]
        r = cli(lan, "--json", "watch", "--seconds", "0.5", identity=f"{sec}/alice", timeout=15)
        assert r.returncode == 0 and all(json.loads(l)["estopped"] for l in r.stdout.splitlines()[1:]), r
        r = cli(lan, "--json", "estop", "--release", identity=f"{sec}/alice", timeout=15)
        assert r.returncode == 0, (r, d.text())
        texts += [x["reason"] for x in replies(r)]
        assert "identity CN=alice,O=handeye" in d.text(), d.text()
        print("journal: " + next(l for l in d.log if "CN=alice" in l).strip())

        # The observer reads state, and cannot command.
        r = cli(lan, "--json", "status", identity=f"{sec}/bob", timeout=15)
        assert r.returncode == 0, (r, d.text())
        r = cli(lan, "--json", "watch", "--seconds", "0.5", identity=f"{sec}/bob", timeout=15)
        assert r.returncode == 0 and r.stdout.strip(), r
        t0 = time.monotonic()
        r = cli(lan, "home", identity=f"{sec}/bob", timeout=15)
        assert r.returncode == 1 and "bob may not send commands" in r.stderr, r
        assert time.monotonic() - t0 < 10, "refused at once, not after a wait"
        r = cli(lan, "estop", identity=f"{sec}/bob", timeout=15)
        assert r.returncode == 1, r
        assert "CN=bob" not in d.text(), d.text()

        # The capture holds the daemon, the operator and the observer only:
        # the strangers below are not secure participants, and what they send
        # in clear is their own.
        data, err = cap.stop()
        assert len(data) > 20000, ("the capture saw the traffic", len(data), err)
        texts = [t for t in texts if len(t) >= 8]
        assert texts, texts
        leaked = [t for t in texts if t.encode() in data]
        assert not leaked, ("reply texts in plain form on the wire", leaked)
        # Discovery is encrypted too. The topic names do cross in clear, but
        # only inside the permissions documents that the authentication
        # handshake exchanges (<topic>...</topic>, as the standard has it);
        # endpoint discovery, which would carry them bare, does not.
        for word in (b"handeye/command", b"handeye/reply", b"handeye/joints"):
            at = [i for i in range(len(data)) if data.startswith(word, i)]
            bare = [i for i in at if data[max(0, i - 7):i] != b"<topic>"]
            assert not bare, ("a topic name outside the permissions documents", word, len(at),
                              [data[max(0, i - 96):i + 32] for i in bare])
        # Those without a valid identity of this CA see nothing.
        r = cli(lan, "status", timeout=4)
        assert r.returncode == 3, (r, "no identity")
        r = cli(lan, "status", identity=f"{other}/mallory", timeout=6)
        assert r.returncode == 3, (r, "another CA")
        r = cli(lan, "home", identity=f"{other}/mallory", timeout=6)
        assert r.returncode == 3, (r, "another CA's command")
        r = cli(lan, "status", identity=f"{sec}/old", timeout=6)
        assert r.returncode == 1 and "refused identity" in r.stderr, (r, "expired")
        r = cli(lan, "status", identity=f"{sec}/nobody", timeout=6)
        assert r.returncode == 2 and "nobody" in r.stderr, r
        assert "CN=mallory" not in d.text() and "CN=old" not in d.text(), d.text()

        # The live view on the client's host with the operator's identity:
        # the latched status, the joints and the camera image reach it, and
        # its e-stop button stops the daemon; with the observer's, it shows
        # the same and its commands are refused.
        for who, may_command in (("alice", True), ("bob", False)):
            port = 18000 + int(tag) % 1000 + (0 if may_command else 1)
            view = subprocess.Popen(["ip", "netns", "exec", ns_c, f"{bin_dir}/handeye-view", "--domain", domain,
                                     "--port", str(port), "--identity", f"{sec}/{who}"],
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                    env=env_for(lan, if_c, addr_d))
            children.append(view)
            try:
                line = view.stdout.readline()
                assert line.startswith(f"handeye-view: http://127.0.0.1:{port}/"), line
                state = None
                for _ in range(60):
                    code, body = http(port, "state.json")
                    state = json.loads(body) if code == 200 else None
                    if state and state["daemon"] and state["joints"] and state["joints"][0].get("position") is not None:
                        break
                    time.sleep(0.5)
                assert state and state["daemon"]["state"] == "running", state
                assert [j["name"] for j in state["joints"]] == ["J1", "J2", "J3", "pan", "tilt"], state["joints"]
                for _ in range(60):
                    code, jpeg = http(port, "camera.jpg")
                    if code == 200:
                        break
                    time.sleep(0.5)
                assert code == 200 and jpeg.startswith(b"\xff\xd8"), (who, code, jpeg[:64])
                code, body = http(port, "command", b'{"kind": "estop"}')
                said = json.loads(body)
                if may_command:
                    assert code == 200 and said["outcome"] == "done", said
                    r = cli(lan, "--json", "status", identity=f"{sec}/alice", timeout=15)
                    assert json.loads(r.stdout)["estopped"], r
                    code, body = http(port, "command", b'{"kind": "estop_release"}')
                    assert code == 200 and json.loads(body)["outcome"] == "done", body
                else:
                    assert said["outcome"] == "not allowed" and "bob may not send commands" in said["reason"], said
            finally:
                view.send_signal(signal.SIGTERM)
                view.wait(timeout=30)
            assert view.returncode == 0, view.stdout.read()
        assert "CN=bob" not in d.text(), "the observer's view sent nothing"
        print("secure: handeye-view as operator (state, image, e-stop) and as observer (state, image, refused)")

    finally:
        d.stop()
    print(f"secure: operator ok, observer refused, strangers see nothing; capture {len(data)} bytes, "
          f"none of {len(texts)} reply texts in plain form")

    # A daemon whose identity is missing refuses to start, naming the file.
    os.rename(f"{sec}/handeyed/key.pem", f"{sec}/handeyed/key.pem.away")
    path = f"{work}/handeyed-secure.yaml"
    r = subprocess.run(["ip", "netns", "exec", ns_d, handeyed, "--config", path, "--domain", domain,
                        "--state-dir", f"{work}/state"], capture_output=True, text=True,
                       env=env_for(lan, if_d, addr_c), timeout=60)
    assert r.returncode == 2 and "handeyed/key.pem" in r.stderr, r
    print("a daemon without its key refuses to start, naming it")
finally:
    remove_hosts()
    shutil.rmtree(work, ignore_errors=True)
r = sh("ip", "netns", "list")
assert ns_d not in r.stdout and ns_c not in r.stdout, r.stdout
print("remote DDS: ok")
