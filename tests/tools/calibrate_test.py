#!/usr/bin/env python3
"""handeye-calibrate from the outside: synthetic views of a known pair in,
the pair's intrinsics and baseline out (within 0.5 %), pairs without the
board named and left out, bad usage refused."""
import json
import os
import struct
import subprocess
import sys
import tempfile
import zlib

tool = sys.argv[1]
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def run(*args):
    return subprocess.run([tool, *args], capture_output=True, text=True, timeout=300)


with tempfile.TemporaryDirectory() as d:
    r = run("synthesize", "--out", d, "--pairs", "14")
    check(r.returncode == 0, f"synthesize: {r.stderr}")
    # One right image without the board: a grey PNG of the same size.
    raw = b"".join(b"\x00" + b"\x80" * (3 * 640) for _ in range(480))

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xffffffff)

    with open(os.path.join(d, "right_0005.png"), "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 640, 480, 8, 2, 0, 0, 0)) +
                chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))
    out = os.path.join(d, "stereo.yaml")
    r = run("stereo", "--left", d + "/left_*.png", "--right", d + "/right_*.png", "--board", "9x6",
            "--square", "0.03", "--json", "--out", out)
    check(r.returncode == 0, f"stereo: exit {r.returncode}: {r.stderr}")
    if r.returncode == 0:
        j = json.loads(r.stdout)
        print(json.dumps(j))
        truth = {"left": (610, 606, 322.5, 238.2), "right": (604, 601, 317.1, 243.8)}
        for side, (fx, fy, cx, cy) in truth.items():
            check(abs(j[side]["fx"] / fx - 1) < 0.005, f"{side} fx {j[side]['fx']} vs {fx}")
            check(abs(j[side]["fy"] / fy - 1) < 0.005, f"{side} fy {j[side]['fy']} vs {fy}")
            check(abs(j[side]["cx"] - cx) < 2 and abs(j[side]["cy"] - cy) < 2, f"{side} principal point")
        b = (0.10 ** 2 + 0.001 ** 2 + 0.0005 ** 2) ** 0.5
        check(abs(j["baseline_m"] / b - 1) < 0.005, f"baseline {j['baseline_m']} vs {b}")
        check(j["rms_px"] < 0.3, f"rms {j['rms_px']}")
        check(j["pairs"] == 13 and j["left_out"] == 1, f"pairs {j['pairs']}, left out {j['left_out']}")
        check("left_0005.png / " in r.stderr and "right_0005.png: no 9x6 board in the right image" in r.stderr,
              f"the refused pair is named: {r.stderr!r}")
        check(open(out).read().startswith("%YAML:1.0"), "the file is OpenCV YAML")
    # The mount on the head, from the nine synthetic head views, into the file.
    r = run("head", "--views", d + "/views.txt", "--board", "9x6", "--square", "0.03", "--calibration", out,
            "--head-base", "-0.12,0,0.62", "--json")
    check(r.returncode == 0, f"head: exit {r.returncode}: {r.stderr}")
    if r.returncode == 0:
        h = json.loads(r.stdout)
        print(json.dumps(h))
        truth = (0.03, 0.05, 0.04)  # the sim's mount (synthesize's example_mount)
        for got, want in zip(h["left_in_head"]["translation"], truth):
            check(abs(got - want) < 0.005, f"mount translation {h['left_in_head']['translation']} vs {truth}")
        check(h["views"] == 9 and h["rms_px"] < 0.5, f"head: {h}")
        text = open(out).read()
        check("left_in_head" in text and "head_base_in_root" in text and "left_camera_matrix" in text,
              "the mount is added, the rest kept")
    with open(d + "/bad_views.txt", "w") as f:
        f.write("0.1 0.2 head_0000.png\n0.1 oops head_0001.png\n")
    r = run("head", "--views", d + "/bad_views.txt", "--board", "9x6", "--square", "0.03", "--calibration", out,
            "--head-base", "0,0,0")
    check(r.returncode == 1 and "bad_views.txt:2: expected PAN TILT IMAGE" in r.stderr, f"bad views: {r.stderr!r}")

    # Bad usage and too few pairs.
    r = run("stereo", "--left", d + "/left_*.png", "--right", d + "/right_*.png", "--board", "9by6",
            "--square", "0.03", "--out", out)
    check(r.returncode == 2 and "handeye-calibrate stereo: --board: '9by6': expected COLSxROWS" in r.stderr, f"bad board: {r.returncode} {r.stderr!r}")
    r = run("stereo", "--left", d + "/left_000[0-3].png", "--right", d + "/right_000[0-3].png", "--board", "9x6",
            "--square", "0.03", "--out", os.path.join(d, "few.yaml"))
    check(r.returncode == 1 and "only 4 of 4 pairs" in r.stderr, f"too few: {r.returncode} {r.stderr!r}")
    check(not os.path.exists(os.path.join(d, "few.yaml")), "nothing written when it fails")
    r = run("stereo", "--left", d + "/left_*.png", "--right", d + "/nothing_*.png", "--board", "9x6",
            "--square", "0.03", "--out", out)
    check(r.returncode == 1 and "--right 0" in r.stderr, f"unmatched globs: {r.stderr!r}")

if failures:
    print(f"{len(failures)} check(s) failed")
    sys.exit(1)
print("handeye-calibrate: all checks passed")
