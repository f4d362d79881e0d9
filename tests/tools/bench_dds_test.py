#!/usr/bin/env python3
"""handeye-bench dds prints the documented JSON object (it starts its own
handeyed and ddsperf on loopback); figures belong together, speed unchecked."""
import json
import os
import subprocess
import sys

bench = sys.argv[1]
domain = str(90 + (os.getpid() % 20) * 2)  # 90-129 (tests/CMakeLists.txt): the bench uses domain + 1 too
for extra in ([], ["--secure"]):  # plain, and with DDS Security on both sides (ddsperf too)
    out = subprocess.run([bench, "dds", "--json", "--count", "200", "--domain", domain, *extra],
                         check=True, capture_output=True, text=True, timeout=120).stdout
    r = json.loads(out)
    assert set(r) == {"roundtrip_us", "ddsperf_roundtrip_us", "rt_publish_cost_us", "ratio_p50",
                      "commands", "secure", "command", "daemon_hops_us"}, r
    hops = r["daemon_hops_us"]
    assert 0 < hops["arrival_p50"] <= hops["arrival_p99"] and 0 < hops["handling_p50"] <= hops["handling_p99"], r
    # Both hops happen within the round trip the client measured.
    assert hops["arrival_p50"] + hops["handling_p50"] < r["roundtrip_us"]["p99"], r
    assert r["commands"] == 200 and r["secure"] == bool(extra), r
    for key in ("roundtrip_us", "ddsperf_roundtrip_us", "rt_publish_cost_us"):
        assert 0 < r[key]["p50"] <= r[key]["p99"], r
    assert abs(r["ratio_p50"] - r["roundtrip_us"]["p50"] / r["ddsperf_roundtrip_us"]["p50"]) < 0.05, r
print("bench dds JSON, plain and secure: ok")
