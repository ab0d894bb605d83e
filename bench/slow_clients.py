#!/usr/bin/env python3
"""medmeshd under a slowloris crowd: N connections that send their headers one byte per second
(reconnecting when the header deadline closes them) for D seconds, while one client polls /healthz
every 50 ms and another posts a mesh to /v1/optimize back to back. Prints /healthz p50/p99 and the
optimize median under load against its unloaded median (same process, same input).

    bench/slow_clients.py [BUILD_DIR] [--connections 200] [--seconds 60]
Standard library only (python3 from Debian)."""
import argparse
import http.client
import os
import pathlib
import selectors
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent


def post(port, body):
    t = time.monotonic()
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    c.request("POST", "/v1/optimize", body, {"Content-Type": "application/x-ply"})
    r = c.getresponse()
    r.read()
    c.close()
    if r.status != 200:
        raise RuntimeError(f"optimize answered {r.status}")
    return time.monotonic() - t


def probe(port):
    t = time.monotonic()
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    c.request("GET", "/healthz")
    r = c.getresponse()
    r.read()
    c.close()
    return time.monotonic() - t, r.status


def percentile(values, q):
    s = sorted(values)
    return s[min(len(s) - 1, int(q * len(s)))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build", nargs="?", default=str(ROOT / "build"))
    ap.add_argument("--connections", type=int, default=200)
    ap.add_argument("--seconds", type=float, default=60)
    a = ap.parse_args()
    build = pathlib.Path(a.build)
    cli, server = build / "cli" / "medmesh", build / "server" / "medmeshd"
    work = pathlib.Path(tempfile.mkdtemp())
    subprocess.run([cli, "synth", work / "synth", "--count", "1", "--kinds", "blob", "--hr-spacing", "0.5",
                    "--seed", "3"], check=True, capture_output=True)
    body = (work / "synth" / "synth_blob_000" / "coarse.ply").read_bytes()
    cores = os.cpu_count() or 1
    proc = subprocess.Popen([server, "--port", "0", "--port-file", work / "port", "--workers", "1",
                             "--threads-per-job", str(cores), "--log-level", "warn"],
                            stderr=open(work / "server.log", "wb"))
    try:
        for _ in range(400):
            if (work / "port").exists() and (work / "port").read_text().strip():
                break
            time.sleep(0.05)
        port = int((work / "port").read_text())
        post(port, body)  # warm-up
        unloaded = statistics.median(post(port, body) for _ in range(5))

        stop = time.monotonic() + a.seconds
        probes, optimizes, failures = [], [], []

        def poll_health():
            while time.monotonic() < stop:
                seconds, status = probe(port)
                (probes if status == 200 else failures).append(seconds)
                time.sleep(0.05)

        def keep_optimizing():
            while time.monotonic() < stop:
                optimizes.append(post(port, body))

        sel = selectors.DefaultSelector()
        reconnects = 0

        def open_slow():
            s = socket.create_connection(("127.0.0.1", port))
            s.setblocking(False)
            s.send(b"GET /v1/models HTTP/1.1\r\nHost: x\r\nX-Slow: ")
            sel.register(s, selectors.EVENT_READ)
            return s

        slow = {open_slow() for _ in range(a.connections)}
        workers = [threading.Thread(target=poll_health), threading.Thread(target=keep_optimizing)]
        for w in workers:
            w.start()
        while time.monotonic() < stop:
            for s in list(slow):
                try:
                    s.send(b"a")
                except OSError:
                    pass
            deadline = time.monotonic() + 1.0
            while time.monotonic() < deadline:
                for key, _ in sel.select(timeout=max(0.0, deadline - time.monotonic())):
                    s = key.fileobj
                    try:
                        data = s.recv(65536)
                    except OSError:
                        data = b""
                    if not data:  # answered (408) and closed: come back, as an attacker would
                        sel.unregister(s)
                        s.close()
                        slow.discard(s)
                        slow.add(open_slow())
                        reconnects += 1
        for w in workers:
            w.join()
        loaded = statistics.median(optimizes)
        print(f"{a.connections} slow connections for {a.seconds:.0f} s ({reconnects} reconnects after 408), "
              f"{cores} cores, input {len(body)} bytes of PLY")
        print(f"/healthz: {len(probes)} probes, p50 {percentile(probes, 0.5) * 1e3:.1f} ms, "
              f"p99 {percentile(probes, 0.99) * 1e3:.1f} ms, max {max(probes) * 1e3:.1f} ms, {len(failures)} not 200")
        print(f"/v1/optimize: unloaded median {unloaded:.3f} s (5 runs), under load median {loaded:.3f} s "
              f"({len(optimizes)} runs): ratio {loaded / unloaded:.2f}")
    finally:
        proc.terminate()
        proc.wait(timeout=60)


if __name__ == "__main__":
    sys.exit(main())
