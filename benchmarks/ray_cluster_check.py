"""
Check that a sweep of benchmark cells on a Ray cluster of two nodes loses nothing when a worker process and then
a whole node die in the middle of it.

The script starts a Ray head node (1 CPU) and a second node (1 CPU) on this machine with ``ray start``, runs
tiny learning-curve cells (``learning_curves.CellTask`` on the embedded dataset, a few dozen gradient steps, 1
episode per preference) with the core's ``run_cells(..., ray_address=<head>)``, and from a second thread

1. kills (SIGKILL) the worker process of the second node while it runs a cell, then
2. kills the second node's raylet while it runs another cell, which takes the node and its workers down.

It then runs the same cells one after the other in this process and checks that the sweep stored every cell
exactly once, that each killed cell was run again (and the attempt that stored it is not a killed one), and that
every cell's results (all but ``metadata``: timings, pids) are identical to the serial run's. Finally it stops
Ray with ``ray stop --force``, which ends every Ray process of this user on this machine (run it where no other Ray
runs), and writes ``--out`` (default ``benchmarks/results/ray_cluster_check/ray_cluster_check.json``); it exits 1
if a check failed.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/ray_cluster_check.py
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import ray

sys.path.insert(0, str(Path(__file__).resolve().parent))

from core import METHODS, RESULTS, CellStore, Timer, provenance, run_cells  # noqa: E402
from learning_curves import CellTask, Protocol, train_cell  # noqa: E402

from sb3_prmorl import load_dataset  # noqa: E402
from sb3_prmorl._io import write_text_atomic  # noqa: E402
from sb3_prmorl.data import MODataset  # noqa: E402

REPO = Path(__file__).resolve().parent.parent


def logged_runner(log: Path) -> Callable[[CellTask, MODataset], dict[str, Any]]:
    """:func:`train_cell` that appends a start and an end line (cell, pid, Ray node) per attempt to ``log``."""

    def run_logged_cell(task: CellTask, dataset: MODataset) -> dict[str, Any]:
        def event(kind: str) -> None:
            line = {
                "event": kind,
                "cell": task.name,
                "pid": os.getpid(),
                "time": time.time(),
                "node": ray.get_runtime_context().get_node_id(),
            }
            with open(log, "a", encoding="utf-8") as file:  # one short append per line: lines do not interleave
                file.write(json.dumps(line) + "\n")

        event("start")
        cell = train_cell(task, dataset)
        event("end")
        return cell

    return run_logged_cell


def read_events(log: Path) -> list[dict[str, Any]]:
    """The attempt log's lines."""
    return [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []


def raylet(node_manager_port: int) -> tuple[int, str]:
    """The pid and Ray node id of the raylet listening on ``node_manager_port``."""
    for proc in Path("/proc").iterdir():
        try:
            args = (proc / "cmdline").read_bytes().decode().split("\0")
        except (OSError, ValueError):
            continue
        if args[0].endswith("/raylet") and f"--node_manager_port={node_manager_port}" in args:
            node_id = next(arg.split("=", 1)[1] for arg in args if arg.startswith("--node_id="))
            return int(proc.name), node_id
    raise RuntimeError(f"no raylet on node manager port {node_manager_port}")


def kill_mid_cell(
    log: Path, node_id: str, raylet_pid: int, done: threading.Event, kills: list[dict[str, Any]], delay: float
) -> None:
    """
    Kill the worker that runs a cell on node ``node_id`` ``delay`` seconds into the cell, then the node's raylet
    ``delay`` seconds into a cell started there after that; each only while that cell still runs.
    """
    targets = [("worker process", None), ("raylet of node 2", raylet_pid)]
    while targets and not done.is_set():
        events = read_events(log)
        ended = {(e["cell"], e["pid"]) for e in events if e["event"] == "end"}
        after = kills[-1]["time"] if kills else 0.0
        running = [
            e
            for e in events
            if e["event"] == "start" and e["node"] == node_id and e["time"] > after
            and (e["cell"], e["pid"]) not in ended and time.time() - e["time"] >= delay
        ]  # fmt: skip
        if running:
            start = running[0]
            what, pid = targets.pop(0)
            pid = start["pid"] if pid is None else pid
            os.kill(pid, signal.SIGKILL)
            now = time.time()
            kills.append({"killed": what, "pid": pid, "while_running": start["cell"], "worker_pid": start["pid"],
                          "time": now, "seconds_into_cell": now - start["time"]})  # fmt: skip
            print(f"killed the {what} (pid {pid}) while it ran {start['cell']}", flush=True)
        time.sleep(0.2)


def tiny_tasks(steps: int, seeds: list[int], methods: list[str]) -> list[CellTask]:
    """One cell per method x seed on the embedded dataset: 1 episode per preference cut at 30 steps, 1 thread."""
    protocol = Protocol(checkpoints=(steps,), episodes=1, adapt=False, threads=1, max_steps=30)
    return [
        CellTask(f"embedded_{method}_steps{steps}_s{seed}", "embedded", method, seed, "MO-HalfCheetah-v2", {}, protocol)
        for method in methods
        for seed in seeds
    ]


def fronts(cell: dict[str, Any]) -> list[dict[str, Any]]:
    """A stored cell's fronts per checkpoint, less what differs between runs (timings)."""
    return [
        {variant: {k: v for k, v in front.items() if k != "seconds"} for variant, front in point.items()
         if isinstance(front, dict) and "hypervolume" in front}
        for point in cell["checkpoints"]
    ]  # fmt: skip


def stored_cells(store: CellStore, stores: list[str]) -> Callable[[CellTask, dict], None]:
    """Stores each returned cell exclusively (a second store of a cell keeps the first) and counts the stores."""

    def on_result(task: CellTask, cell: dict[str, Any]) -> None:
        if store.create(task.name, cell):
            stores.append(task.name)

    return on_result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--port", type=int, default=6390, help="the head's GCS port (default 6390)")
    parser.add_argument("--node-manager-port", type=int, default=6391, help="node 2's raylet port (default 6391)")
    parser.add_argument("--steps", type=int, default=60, help="gradient steps per cell (default 60)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--methods", nargs="+", choices=list(METHODS), default=["bcp", "morvs", "mse"])
    parser.add_argument("--kill-delay", type=float, default=2.0, help="seconds into a cell to kill (default 2)")
    parser.add_argument("--out", type=Path, default=RESULTS / "ray_cluster_check" / "ray_cluster_check.json")
    args = parser.parse_args()

    work = Path(tempfile.mkdtemp(prefix="prmorl_ray_", dir="/tmp"))
    token = work / "token"
    token.write_text(secrets.token_hex(32))
    # The cluster's processes and this driver share one token, kept in the work folder instead of ~/.ray.
    os.environ.update(
        RAY_AUTH_TOKEN_PATH=str(token),
        RAY_USAGE_STATS_ENABLED="0",
        OMP_NUM_THREADS="1",
        PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])),
    )
    ray_cli = str(Path(sys.executable).parent / "ray")
    head = f"127.0.0.1:{args.port}"
    # Both nodes reserve 1 CPU: the cells' torch threads (1) make them run one cell each at a time.
    commands = [
        [ray_cli, "start", "--head", "--port", str(args.port), "--num-cpus", "1", "--include-dashboard=false",
         "--temp-dir", str(work / "ray"), "--disable-usage-stats"],
        [ray_cli, "start", "--address", head, "--num-cpus", "1", "--node-manager-port", str(args.node_manager_port),
         "--disable-usage-stats"],
    ]  # fmt: skip
    tasks = tiny_tasks(args.steps, args.seeds, args.methods)
    dataset = {"embedded": load_dataset("embedded")}
    log = work / "attempts.jsonl"
    kills: list[dict[str, Any]] = []
    stores: list[str] = []
    cluster_store, serial_store = CellStore(work / "cluster"), CellStore(work / "serial")
    report: dict[str, Any] = {
        **provenance(),
        "cluster_commands": [shlex.join(["ray", *command[1:]]) for command in commands],
        "cells": [task.name for task in tasks],
    }
    try:
        for command in commands:
            subprocess.run(command, check=True, capture_output=True, text=True)
        raylet_pid, node_id = raylet(args.node_manager_port)
        done = threading.Event()
        killer = threading.Thread(target=kill_mid_cell, args=(log, node_id, raylet_pid, done, kills, args.kill_delay))
        killer.start()
        with Timer() as cluster:
            try:
                run_cells(
                    tasks, dataset, logged_runner(log), stored_cells(cluster_store, stores), head,
                    modules=("learning_curves", __name__),
                )  # fmt: skip
            finally:
                done.set()
                killer.join()
        report["cluster_seconds"] = cluster.seconds
    finally:
        stop = subprocess.run([ray_cli, "stop", "--force"], capture_output=True, text=True)
        report["ray_stop"] = stop.stdout.strip().splitlines()[-1:] + stop.stderr.strip().splitlines()[-1:]

    with Timer() as serial:
        run_cells(tasks, dataset, train_cell, stored_cells(serial_store, []))
    report["serial_seconds"] = serial.seconds

    events = read_events(log)
    killed_pids = {kill["worker_pid"] for kill in kills}
    cells = {}
    for task in tasks:
        starts = [e for e in events if e["event"] == "start" and e["cell"] == task.name]
        stored = cluster_store.load(task.name) or {"checkpoints": [], "machine": {"pid": None}}
        last = fronts(stored)[-1] if stored["checkpoints"] else {}
        cells[task.name] = {
            "attempts": [{"pid": e["pid"], "node": "node 2" if e["node"] == node_id else "head"} for e in starts],
            "stored_by_pid": stored["machine"]["pid"],
            "stored_by_a_killed_worker": stored["machine"]["pid"] in killed_pids,
            "complete": task.is_complete(stored),
            "identical_to_serial": fronts(stored) == fronts(serial_store.load(task.name)),
            **{key: front[key] for front in last.values() for key in ("hypervolume", "sparsity", "expected_utility")},
        }
    rerun = all(
        len(cells[kill["while_running"]]["attempts"]) > 1
        and not cells[kill["while_running"]]["stored_by_a_killed_worker"]
        for kill in kills
    )
    leftovers = sorted(p.name for p in (work / "cluster").iterdir() if p.name.startswith("."))
    report.update(
        kills=kills,
        retries=sum(len(cell["attempts"]) - 1 for cell in cells.values()),
        every_killed_cell_run_again=rerun,
        stores=len(stores),
        temporary_files_left=leftovers,
        every_cell_stored_once=sorted(stores) == sorted(report["cells"]) and all(c["complete"] for c in cells.values()),
        all_identical_to_serial=all(cell["identical_to_serial"] for cell in cells.values()),
        results=cells,
        load_average_end=list(os.getloadavg()),
        ray=ray.__version__,
        finished_utc=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    )
    write_text_atomic(args.out, json.dumps(report, indent=1))
    keys = ("kills", "retries", "stores", "every_cell_stored_once", "every_killed_cell_run_again",
            "all_identical_to_serial")  # fmt: skip
    print(json.dumps({key: report[key] for key in keys}, indent=1))
    shutil.rmtree(work)
    ok = report["every_cell_stored_once"] and report["all_identical_to_serial"] and len(kills) == 2 and rerun
    ok = ok and not leftovers
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
