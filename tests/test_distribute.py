"""Shared-out searches give the very same map: any number of workers, Dask, lost workers, kill and resume."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time

import pytest
from pcr_certify.certify.box import SPLIT_RATIO, Box
from pcr_certify.certify.engine import MapSpec
from pcr_certify.certify.paver import cut_frontier, pave, search
from pcr_certify.jobs import certify_robot, run_settings
from pcr_certify.regions.checkpoint import checkpoint_path
from pcr_certify.regions.mapfile import load_map, make_map, write_map
from pcr_certify.regions.verify import CheckerSpec, verify_document

from tests.helpers import EXAMPLES, ROOT, reference_robot

BOX = Box((-0.006, -0.006, -0.06), (0.006, 0.006, 0.06))
EPS = tuple(w / 4 for w in BOX.widths)


def map_bytes(m, tmp_path, name) -> bytes:
    """The map's leaves and tables as written (timing left out): what 'the same map' means."""
    m.run = {k: v for k, v in m.run.items() if k != "seconds"}
    path = tmp_path / name
    write_map(path, m)
    return path.read_bytes()


@pytest.fixture(scope="module")
def frr():
    return reference_robot("FRR")


def spec_for(robot, box=BOX, eps=EPS):
    return MapSpec(robot, run_settings(box, eps), box, CheckerSpec(robot, box, None, False, SPLIT_RATIO))


@pytest.fixture(scope="module")
def serial_leaves(frr):
    """The reference: the whole search from the root in this process, no frontier, no pool."""
    spec = spec_for(frr)
    problem = spec.build()
    from pcr_certify.certify.box import depths_for
    from pcr_certify.certify.paver import tree_order

    leaves, _, _ = search(problem, problem.root(BOX), depths_for(BOX, EPS))
    return tree_order(leaves)


def test_two_workers_give_the_map_of_one(frr, serial_leaves):
    one, stats_one = certify_robot(frr, BOX, EPS, workers=1)
    two, stats_two = certify_robot(frr, BOX, EPS, workers=2)
    assert one.leaves == serial_leaves
    assert two.leaves == serial_leaves
    assert stats_one["boxes"] == stats_two["boxes"]


def test_subtrees_finishing_in_any_order_give_the_same_map(frr, serial_leaves):
    """An executor that runs the subtrees at once but hands the results back shuffled."""
    from concurrent.futures import Future

    import pcr_certify.certify.paver as paver

    class Shuffled:
        workers = 2

        def submit(self, fn, *args):
            f = Future()
            f.set_result(fn(*args))
            return f

    original = paver.as_completed
    paver.as_completed = lambda executor, futures: random.Random(7).sample(list(futures), len(futures))
    try:
        paving = pave(spec_for(frr), BOX, EPS, executor=Shuffled())
    finally:
        paver.as_completed = original
    assert len(paving.subtrees) > 2
    assert paving.leaves == serial_leaves


dask_distributed = pytest.importorskip("dask.distributed")


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as c:
        yield c


def test_dask_cluster_gives_the_same_map(frr, serial_leaves, cluster):
    m, _ = certify_robot(frr, BOX, EPS, workers=2, scheduler=cluster.scheduler_address)
    assert m.leaves == serial_leaves


def test_a_lost_dask_worker_costs_only_its_subtree(frr, serial_leaves, cluster):
    from dask.distributed import Client

    with Client(cluster.scheduler_address) as client:
        client.workers = 2
        pids = client.run(os.getpid)
        victim = sorted(pids.values())[0]
        killed = []

        def kill_one(paving):
            if not killed:            # after the first subtree is back: the others are in flight
                os.kill(victim, signal.SIGKILL)
                killed.append(victim)

        paving = pave(spec_for(frr), BOX, EPS, executor=client, on_subtree=kill_one)
        assert killed
        assert paving.leaves == serial_leaves
        client.wait_for_workers(2, timeout=60)     # the nanny restarts it for the next test


def test_a_run_killed_at_a_random_moment_resumes_to_the_same_map(tmp_path):
    """SIGKILL mid-run, then --resume: the map equals an uninterrupted run's; no torn file remains.

    The checkpoint left behind is a partial map: it is read as data (never
    unpickled) and its finished leaves verify.
    """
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
        load_map(resumed)
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert not leftovers or all(p.startswith(".") for p in leftovers)   # temporaries never take the final name
    checkpoint = checkpoint_path(resumed)
    if checkpoint.exists():         # whatever moment the kill came, the checkpoint is a whole partial map
        partial = load_map(checkpoint)
        assert partial.partial is not None
        verify_document(partial)
    subprocess.run([*cmd, "--out", str(resumed), "--resume"], check=True, env=env, capture_output=True)
    a, b = load_map(resumed), load_map(whole)
    assert a.leaves == b.leaves
    assert {k: v for k, v in a.run.items() if k != "seconds"} == {k: v for k, v in b.run.items() if k != "seconds"}
    assert not checkpoint_path(resumed).exists()


def test_a_damaged_or_foreign_checkpoint_is_refused_in_one_line(tmp_path, capsys):
    from pcr_certify.cli import main

    out = tmp_path / "m.json"
    args = ["run", str(EXAMPLES / "3-FRR.toml"), "--box", "-0.004", "0.004", "-0.004", "0.004", "-0.04", "0.04",
            "--eps", "0.5", "--workers", "1", "--quiet", "--out", str(out), "--resume"]
    checkpoint_path(out).write_bytes(b"\x80\x05 not a map")
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "checkpoint" in err[0]
    robot = reference_robot("FRR")
    box = Box((-0.004, -0.004, -0.04), (0.004, 0.004, 0.04))
    settings = run_settings(box, tuple(w / 4 for w in box.widths))           # another eps: another run's work
    problem = MapSpec(robot, settings, box).build()
    from pcr_certify.certify.box import depths_for

    leaves, nodes, _ = cut_frontier(problem, box, depths_for(box, settings.eps), 4)
    partial = make_map(robot, box, settings, leaves, {"boxes": 0, "leaves": len(leaves), "seconds": None,
                                                      "stopped_early": None}, "0", "2",
                       partial={"frontier": [n.box.path for n in nodes], "done": []})
    write_map(checkpoint_path(out), partial)
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "settings" in err[0]
    # this run's settings, but an older engine's leaves: a fresh run would not repeat them
    settings = run_settings(box, tuple(w * 0.5 for w in box.widths))
    old = make_map(robot, box, settings, [], {"boxes": 0, "leaves": 0, "seconds": None, "stopped_early": None},
                   "0", "2", partial={"frontier": [n.box.path for n in nodes], "done": []})
    write_map(checkpoint_path(out), old)
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "engine.engine: expected engine version" in err[0] and "'2'" in err[0]
    assert not out.exists()


def test_resume_reads_no_pickle(tmp_path):
    """A checkpoint is a map: nothing in resuming one can run code (no pickle anywhere in the reader)."""
    import ast

    for module in ("regions/checkpoint.py", "regions/mapfile.py", "app/jobs.py"):
        tree = ast.parse((ROOT / module).read_text())
        names = {n.names[0].name for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))} | \
            {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        assert not {"pickle", "dill", "cloudpickle"} & names, module


def test_a_subtree_gets_the_same_leaves_whatever_the_process_examined_before():
    """A box's leaves are a function of the box alone, not of the memos its process filled before: the
    upper half of the 3-RFR example's workspace (cut in x), searched in a fresh problem, and again in one
    that has searched the lower half and then that very half (every count, cell and proof it needs is then
    remembered), gives the same leaves, fold witnesses included; a worker's share of the tree or a resumed
    run differs from a whole run only in what came before.  The half holds proven folds, else the test
    could not fail (it did when a fold's witness pair was chosen among the poses already counted)."""
    robot = reference_robot("RFR")
    root = Box(*zip(*robot.workspace))
    low, high = root.split(0, 0.5)
    eps = tuple(w / 8 for w in root.widths)

    def search_in(problem, box):
        from pcr_certify.certify.box import depths_for
        from pcr_certify.certify.paver import tree_order

        leaves, _, _ = search(problem, problem.root(box), depths_for(root, eps))
        return tree_order(leaves)

    warm = spec_for(robot, root, eps).build()
    search_in(warm, low)
    search_in(warm, high)
    after = search_in(warm, high)
    fresh = search_in(spec_for(robot, root, eps).build(), high)
    assert any(c.kind == "fold" for lf in fresh for cells in lf.legs for c in cells)
    assert after == fresh


def _cell_lookup_in_this_process(pickled: bytes) -> bool:
    """A cell sent here keys a dict as the same cell made here does (run in a fresh process)."""
    import pickle

    from pcr_certify.certify.data import Cell, CellKind, LegBox

    sent = pickle.loads(pickled)
    made = Cell(0.25, 0.5, CellKind.POSTURE, 1, (0.3, 0.4), None, LegBox((0.0,), (0.125,)))
    return {sent: True}.get(made, False) and {made: True}.get(sent, False)


def test_a_cell_hashed_in_one_process_keys_dicts_in_another():
    """A cell remembers its hash, and that hash is of its process (an enum's is a salted str hash): a cell
    sent to a worker started afresh (another salt) must hash there as a cell made there, or the worker's memos
    and proofs miss it.  (Fails with the remembered hash pickled along.)"""
    import multiprocessing
    import pickle

    from pcr_certify.certify.data import Cell, CellKind, LegBox

    cell = Cell(0.25, 0.5, CellKind.POSTURE, 1, (0.3, 0.4), None, LegBox((0.0,), (0.125,)))
    hash(cell)                                  # remembered before it is sent
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        assert pool.apply(_cell_lookup_in_this_process, (pickle.dumps(cell),))


class _ThresholdProbe:
    """A paver problem of one box that records the collector's threshold while it is examined (and may raise)."""

    def __init__(self, fail: bool = False):
        self.fail, self.seen = fail, []

    def root(self, box):
        from pcr_certify.certify.paver import Node

        return Node(box)

    def examine(self, nodes, finest):
        import gc

        self.seen.append(gc.get_threshold()[0])
        if self.fail:
            raise RuntimeError("probe")
        return ["leaf" for _ in nodes]


@pytest.mark.parametrize("fail", [False, True])
def test_a_search_runs_the_cyclic_collector_rarely_and_restores_it(fail):
    """Inside a search (in this process or a worker's) the collector's youngest generation waits for
    ``COLLECT_AFTER`` allocations, not CPython's 700 (its passes over the engine's long-lived memos cost about a
    fifth of a two-worker run); on the way out, normally or by an exception, the caller's threshold is back."""
    import gc

    from pcr_certify.certify.parallel import COLLECT_AFTER

    before = gc.get_threshold()
    gc.set_threshold(700, before[1], before[2])
    try:
        probe = _ThresholdProbe(fail)
        root = Box((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
        if fail:
            with pytest.raises(RuntimeError, match="probe"):
                search(probe, probe.root(root), (1, 1, 1))
        else:
            assert search(probe, probe.root(root), (1, 1, 1))[0] == ["leaf"]
        assert probe.seen == [COLLECT_AFTER]
        assert gc.get_threshold() == (700, before[1], before[2])
    finally:
        gc.set_threshold(*before)


def _threshold_here() -> int:
    import gc

    return gc.get_threshold()[0]


def test_a_pool_worker_collects_rarely_for_its_whole_life():
    """A worker of ``process_pool`` starts with the collector waiting ``COLLECT_AFTER`` allocations, whatever
    its parent had when it forked (here CPython's 700): the tasks' arguments and results, tens of thousands of
    leaves, are unpickled and pickled there outside any search."""
    import gc

    from pcr_certify.certify.parallel import COLLECT_AFTER, process_pool

    before = gc.get_threshold()
    gc.set_threshold(700, before[1], before[2])
    pool = process_pool(1)
    try:
        assert pool.submit(_threshold_here).result() == COLLECT_AFTER
    finally:
        pool.shutdown()
        gc.set_threshold(*before)
