"""Shared-out searches give the very same map: any number of workers, Dask, lost workers, kill and resume."""

from __future__ import annotations

import json
import os
import pickle
import random
import signal
import subprocess
import sys
import time

import pytest
from pcr_certify.certify.box import Box
from pcr_certify.certify.distribute import plan, run_work
from pcr_certify.certify.search import Engine
from pcr_certify.jobs import certify_robot, run_settings
from pcr_certify.regions.checkpoint import checkpoint_path
from pcr_certify.regions.mapfile import leaf_json, read_map

from tests.helpers import EXAMPLES, ROOT, reference_robot

BOX = Box((-0.006, -0.006, -0.06), (0.006, 0.006, 0.06))
EPS = tuple(w / 4 for w in BOX.widths)


def leaves_text(leaves) -> str:
    return json.dumps([leaf_json(lf) for lf in leaves])


def without_timing(doc: dict) -> dict:
    doc = dict(doc)
    doc["run"] = {k: v for k, v in doc["run"].items() if k != "seconds"}
    return doc


@pytest.fixture(scope="module")
def frr():
    return reference_robot("FRR")


@pytest.fixture(scope="module")
def serial_leaves(frr):
    """The reference: the whole search depth-first in this process, no frontier, no pool."""
    engine = Engine(frr, run_settings(BOX, EPS))
    return leaves_text(engine.run(BOX))


def test_two_workers_give_the_map_of_one(frr, serial_leaves):
    _, one, stats_one = certify_robot(frr, BOX, EPS, workers=1)
    _, two, stats_two = certify_robot(frr, BOX, EPS, workers=2)
    assert leaves_text(one) == serial_leaves
    assert leaves_text(two) == serial_leaves
    assert stats_one["boxes"] == stats_two["boxes"]


def test_subtrees_finishing_in_any_order_give_the_same_map(frr, serial_leaves):
    work = plan(frr, run_settings(BOX, EPS), BOX, workers=2)
    assert len(work.nodes) > 2

    class Shuffled:
        """An executor that runs the subtrees at once but hands the results back shuffled."""

        def submit(self, fn, *args):
            from concurrent.futures import Future

            f = Future()
            f.set_result(fn(*args))
            return f

    import pcr_certify.certify.distribute as distribute

    original = distribute._as_completed
    distribute._as_completed = lambda executor, futures: random.Random(7).sample(list(futures), len(futures))
    try:
        leaves, _ = run_work(work, Shuffled())
    finally:
        distribute._as_completed = original
    assert leaves_text(leaves) == serial_leaves


dask_distributed = pytest.importorskip("dask.distributed")


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as c:
        yield c


def test_dask_cluster_gives_the_same_map(frr, serial_leaves, cluster):
    _, leaves, _ = certify_robot(frr, BOX, EPS, workers=2, scheduler=cluster.scheduler_address)
    assert leaves_text(leaves) == serial_leaves


def test_a_lost_dask_worker_costs_only_its_subtree(frr, serial_leaves, cluster):
    from dask.distributed import Client

    with Client(cluster.scheduler_address) as client:
        pids = client.run(os.getpid)
        victim = sorted(pids.values())[0]
        killed = []

        def kill_one(work):
            if not killed:            # after the first subtree is back: the others are in flight
                os.kill(victim, signal.SIGKILL)
                killed.append(victim)

        work = plan(frr, run_settings(BOX, EPS), BOX, workers=2)
        leaves, _ = run_work(work, client, on_done=kill_one)
        assert killed
        assert leaves_text(leaves) == serial_leaves
        client.wait_for_workers(2, timeout=60)     # the nanny restarts it for the next test


def test_a_run_killed_at_a_random_moment_resumes_to_the_same_map(tmp_path):
    """SIGKILL mid-run, then --resume: the map equals an uninterrupted run's; no torn file remains."""
    robot = str(EXAMPLES / "3-FRR.toml")
    box = ["0.0", "0.008", "-0.008", "0.0", "0.0", "0.08"]
    eps = ["0.002", "0.002", "0.02"]
    cmd = [sys.executable, "-m", "pcr_certify.cli", "run", robot, "--box", *box, "--eps", *eps,
           "--workers", "1", "--quiet", "--checkpoint-every", "0.1"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    whole, resumed = tmp_path / "whole.json", tmp_path / "resumed.json"
    t = time.monotonic()
    subprocess.run([*cmd, "--out", str(whole)], check=True, env=env, capture_output=True)
    seconds = time.monotonic() - t

    proc = subprocess.Popen([*cmd, "--out", str(resumed)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    time.sleep(random.Random().uniform(0.3, 0.8) * seconds)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    if resumed.exists():           # it finished before the kill: still a whole map
        read_map(resumed)
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert not leftovers or all(p.startswith(".") for p in leftovers)   # temporaries never take the final name
    checkpoint = checkpoint_path(resumed)
    if checkpoint.exists():         # whatever moment the kill came, the checkpoint is whole
        assert pickle.loads(checkpoint.read_bytes())["format"] == "pcr-certify-checkpoint/1"
    subprocess.run([*cmd, "--out", str(resumed), "--resume"], check=True, env=env, capture_output=True)
    assert without_timing(read_map(resumed)) == without_timing(read_map(whole))
    assert not checkpoint_path(resumed).exists()


def test_a_damaged_or_foreign_checkpoint_is_refused_in_one_line(tmp_path, capsys):
    from pcr_certify.cli import main
    from pcr_certify.regions.checkpoint import save_checkpoint

    out = tmp_path / "m.json"
    args = ["run", str(EXAMPLES / "3-FRR.toml"), "--box", "-0.004", "0.004", "-0.004", "0.004", "-0.04", "0.04",
            "--eps", "0.5", "--workers", "1", "--quiet", "--out", str(out), "--resume"]
    checkpoint_path(out).write_bytes(b"\x80\x05 not a pickle")
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "checkpoint" in err[0]
    robot = reference_robot("FRR")
    box = Box((-0.004, -0.004, -0.04), (0.004, 0.004, 0.04))
    save_checkpoint(checkpoint_path(out), plan(robot, run_settings(box, tuple(w / 4 for w in box.widths)), box))
    assert main(args) == 2                      # eps differs: another run's work
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "settings" in err[0]
    assert not out.exists()
