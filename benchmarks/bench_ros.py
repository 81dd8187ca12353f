"""Benchmark of the ROS backend over loopback: loop period and jitter, and command-to-state latency.

Starts its own roscore on a free port of 127.0.0.1 and a ``baxter-redundancy sim-node`` (ended at the
end), then, with :class:`~baxter_redundancy.ros.BaxterROS` over rospy:

* **loop period** at 100 Hz and 500 Hz: each step reads the joint state, publishes a velocity command
  (a slow sine on left_w2) and waits for its deadline; median period and the 99th percentile of
  ``|period - dt|`` (jitter), overruns. The node publishes its joint states at the loop rate.
* **command-to-state latency**: the time from publishing a velocity step on left_w2 (0 -> 0.2 rad/s or
  back) to the arrival of the first joint state whose velocity shows it, at node rates of 100 and
  500 Hz (it includes waiting for the node's next publication: up to one state period, half of one on
  average; the steps are sent at random phases against the node's ticks).

Usage::

    .venv/bin/python benchmarks/bench_ros.py [--seconds 10] [--steps 100]
"""

from __future__ import annotations

import argparse
import os
import platform
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

import baxter_redundancy as br
from baxter_redundancy.ros import BaxterROS, RospyTransport, msgs
from baxter_redundancy.ros.transport import master_online

SRC = str(Path(br.__file__).resolve().parents[1])


def machine() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        info = dict(line.split(":", 1) for line in out.splitlines() if ":" in line)
        return (
            f"{info['Model name'].strip()}, {info['CPU(s)'].strip()} CPUs, Python {platform.python_version()}"
        )
    except Exception:  # pragma: no cover - no lscpu
        return f"{platform.processor()}, Python {platform.python_version()}"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_node(rate: float) -> subprocess.Popen:
    p = subprocess.Popen(
        [sys.executable, "-m", "baxter_redundancy.cli", "sim-node", "--rate", str(rate), "--quiet"],
        env={**os.environ, "PYTHONPATH": SRC},
        stdout=subprocess.DEVNULL,
    )
    return p


def stop(p: subprocess.Popen) -> None:
    p.send_signal(signal.SIGINT)
    try:
        p.wait(10)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()


def loop_period(rate: float, seconds: float) -> dict[str, float]:
    node = start_node(rate)
    try:
        with BaxterROS(RospyTransport(), arms=("left",), wait=60.0) as robot:
            dt = 1.0 / rate
            n = round(seconds * rate)
            v = np.zeros(7)
            for k in range(n):
                robot.joint_state("left")
                v[6] = 0.2 * np.sin(2 * np.pi * 0.5 * k * dt)
                robot.command_velocity("left", v)
                robot.step(dt)
            t = robot.timing
    finally:
        stop(node)
    jitter = np.abs(t.periods - dt)
    return {
        "median_ms": float(np.median(t.periods) * 1e3),
        "p99_jitter_ms": float(np.percentile(jitter, 99) * 1e3),
        "max_jitter_ms": float(jitter.max() * 1e3),
        "overruns": t.overruns,
        "steps": t.steps,
        "oldest_state_ms": t.worst_state_age * 1e3,
    }


def latency(rate: float, steps: int) -> dict[str, float]:
    node = start_node(rate)
    seen = threading.Event()
    want = {"v": 0.0}
    t_seen = {"t": 0.0}
    try:
        with BaxterROS(RospyTransport(), arms=("left",), wait=60.0) as robot:
            tr = RospyTransport()

            def on_js(m: dict) -> None:
                i = m["name"].index("left_w2")
                if not seen.is_set() and abs(m["velocity"][i] - want["v"]) < 1e-9:
                    t_seen["t"] = time.monotonic()
                    seen.set()

            tr.subscribe(msgs.JOINT_STATES, msgs.TYPES["joint_states"], on_js)
            time.sleep(0.5)
            rng = np.random.default_rng(0)
            out = []
            for k in range(steps):
                want["v"] = 0.2 if k % 2 == 0 else 0.0
                seen.clear()
                v = np.zeros(7)
                v[6] = want["v"]
                t0 = time.monotonic()
                robot.command_velocity("left", v, horizon=0.01)
                end = t0 + 0.15
                while not seen.is_set() and time.monotonic() < end:  # renew within the timeout
                    seen.wait(0.02)
                    if not seen.is_set():
                        robot.command_velocity("left", v, horizon=0.01)
                if seen.is_set():
                    out.append(t_seen["t"] - t0)
                robot.command_velocity("left", v, horizon=0.01)
                time.sleep(0.05 + rng.uniform(0.0, 1.0 / rate))  # a random phase against the node's ticks
            tr.close()
    finally:
        stop(node)
    a = np.array(out) * 1e3
    return {
        "median_ms": float(np.median(a)),
        "p99_ms": float(np.percentile(a, 99)),
        "n": len(a),
        "missed": steps - len(a),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="length of each loop-period run (s)")
    ap.add_argument("--steps", type=int, default=100, help="velocity steps per latency measurement")
    args = ap.parse_args()
    port = free_port()
    uri = f"http://127.0.0.1:{port}"
    home = tempfile.mkdtemp(prefix="bench_ros_")
    os.environ.update({"ROS_MASTER_URI": uri, "ROS_HOME": home, "ROS_IP": "127.0.0.1"})
    core = subprocess.Popen(
        ["roscore", "-p", str(port)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        for _ in range(200):
            if master_online(uri, 0.5):
                break
            time.sleep(0.1)
        print(f"machine: {machine()}; roscore on {uri} (loopback)")
        for rate in (100.0, 500.0):
            r = loop_period(rate, args.seconds)
            print(
                f"loop {rate:g} Hz ({r['steps']} steps): median period {r['median_ms']:.3f} ms, "
                f"p99 |period - dt| {r['p99_jitter_ms']:.3f} ms (max {r['max_jitter_ms']:.2f} ms), "
                f"{r['overruns']} overruns, oldest state read {r['oldest_state_ms']:.2f} ms"
            )
        for rate in (100.0, 500.0):
            r = latency(rate, args.steps)
            print(
                f"command -> joint state, node at {rate:g} Hz: median {r['median_ms']:.2f} ms, "
                f"p99 {r['p99_ms']:.2f} ms ({r['n']} steps, {r['missed']} missed)"
            )
    finally:
        os.killpg(core.pid, signal.SIGINT)
        core.wait(10)


if __name__ == "__main__":
    main()
