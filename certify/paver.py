"""The one paver: bisect a box until a pluggable box test calls every piece a leaf (Codac's ``pave``).

``pave(problem, root, depths, ...)`` knows boxes, eps, budgets and how to
share work out; what a box *is* (regular, singular, undecided, and the proofs
behind it) is the problem's business, through three methods:

* ``problem.root(box) -> Node``: the node of the root box;
* ``problem.examine(nodes, finest) -> [Leaf | Split]``: a batch of open
  nodes (a batch, so a problem can steer with vectorised floats), each
  either finished (a leaf) or to be cut along ``Split.axis`` with the state
  ``Split.state`` its two halves inherit; ``finest[n]`` says the node is no
  wider than eps on any open axis, its last chance;
* ``problem.unfinished(node) -> Leaf``: the leaf of a node a budget
  stopped before it was examined (everything not already final is
  undecided).

A node's outcome depends only on its box and what its parent proved, so
subtrees are independent: the tree is cut breadth-first into a frontier of
subtrees, which are searched on any executor of ``certify.parallel`` and put
back in tree order.  The leaves are the same for any number of workers and
after a resume (finished subtrees are handed back in ``done``).

Problems are shipped to workers as a *spec*: a small hashable, picklable
object whose ``build()`` makes the problem; each worker builds it once and
keeps it (with whatever it memoises) for every subtree it searches.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Protocol

from .box import Box, depths_for
from .parallel import Serial, as_completed, few_collections

__all__ = ["Node", "Split", "Problem", "Paving", "Subtree", "pave", "cut_frontier", "search_subtree", "tree_order",
           "path_key", "UNITS_PER_WORKER", "MIN_UNITS"]

UNITS_PER_WORKER = 16   # subtrees per worker: keeps a pool busy while messages stay few
MIN_UNITS = 16          # even alone: resumable pieces of work for checkpoints


@dataclass
class Node:
    box: Box
    state: Any = None           # what the problem's parent proved, inherited by this box


@dataclass
class Split:
    axis: int
    state: Any = None           # inherited by both halves


class Problem(Protocol):
    def root(self, box: Box) -> Node: ...
    def examine(self, nodes: list[Node], finest: list[bool]) -> list: ...
    def unfinished(self, node: Node): ...


@dataclass
class Subtree:
    """One unit of work: a node of the frontier and, once searched, its leaves."""

    node: Node
    leaves: list | None = None
    boxes: int = 0
    stopped_early: str | None = None


@dataclass
class Paving:
    leaves: list                                 # tree order
    boxes: int                                   # boxes examined (this session and the resumed ones)
    subtrees: list[Subtree] = field(default_factory=list)
    stopped_early: str | None = None
    seconds: float = 0.0


def _finest(box: Box, depths) -> bool:
    return all(box.depth(a) >= d for a, d in enumerate(depths))


def _expand(problem, nodes: list[Node], depths, leaves: list) -> list[Node]:
    """Examine one batch: its leaves go to ``leaves``, the halves of the rest are returned."""
    verdicts = problem.examine(nodes, [_finest(n.box, depths) for n in nodes])
    children: list[Node] = []
    for node, v in zip(nodes, verdicts):
        if isinstance(v, Split):
            lo, hi = node.box.split(v.axis)
            children += [Node(lo, v.state), Node(hi, v.state)]
        else:
            leaves.append(v)
    return children


def cut_frontier(problem, root: Box, depths, size: int) -> tuple[list, list[Node], int]:
    """Breadth-first from the root until ``size`` open nodes (or none) are left.

    Returns the leaves met on the way, the open nodes in tree order, and the
    boxes examined.  Deterministic: a resumed run cuts the same frontier.
    """
    leaves: list = []
    nodes = [problem.root(root)]
    boxes = 0
    while nodes and len(nodes) < size:
        boxes += len(nodes)
        nodes = _expand(problem, nodes, depths, leaves)
    return leaves, nodes, boxes


BATCH = 2048   # nodes examined at once: enough for vectorised steering, few enough for memory


@few_collections()               # the problem's memos are long-lived: see ``parallel.COLLECT_AFTER``
def search(problem, node: Node, depths, deadline: float | None = None, max_boxes: int | None = None):
    """All leaves below ``node``, level by level; (leaves, boxes examined, why it stopped early or None)."""
    leaves: list = []
    level = [node]
    boxes = 0
    while level:
        nxt: list[Node] = []
        for start in range(0, len(level), BATCH):
            spent = _spent(boxes, max_boxes, deadline)
            if spent:
                rest = level[start:] + nxt
                leaves += [problem.unfinished(n) for n in rest]
                return leaves, boxes, spent
            batch = level[start:start + BATCH]
            if max_boxes is not None:
                batch = batch[:max_boxes - boxes]
            boxes += len(batch)
            nxt += _expand(problem, batch, depths, leaves)
            if len(batch) < len(level[start:start + BATCH]):       # the box budget ran out inside the batch
                rest = level[start + len(batch):] + nxt
                leaves += [problem.unfinished(n) for n in rest]
                return leaves, boxes, "max_boxes"
        level = nxt
    return leaves, boxes, None


def _spent(boxes: int, max_boxes: int | None, deadline: float | None) -> str | None:
    if max_boxes is not None and boxes >= max_boxes:
        return "max_boxes"
    if deadline is not None and time.time() >= deadline:
        return "time_limit"
    return None


_BUILT: dict = {}


def built(spec):
    """Worker side: the problem of ``spec``, built once per spec (its memos survive between tasks)."""
    problem = _BUILT.get(spec)
    if problem is None:
        _BUILT.clear()
        problem = _BUILT[spec] = spec.build()
    return problem


def search_subtree(spec, node: Node, depths, deadline, max_boxes):
    """Worker side: search one subtree of the problem ``spec`` builds."""
    return search(built(spec), node, depths, deadline, max_boxes)


def pave(spec, root: Box, eps, *, executor=None, time_limit: float | None = None, max_boxes: int | None = None,
         done: dict[int, Subtree] | None = None, on_subtree=None, expect_frontier=None) -> Paving:
    """Pave ``root`` down to resolution ``eps`` with the problem ``spec.build()`` makes.

    ``executor``: any executor of ``certify.parallel`` (default: this process).
    ``time_limit`` (seconds, one deadline for all subtrees) and ``max_boxes``
    (shared out evenly among the subtrees still to search) end the search
    early: what is left becomes the problem's ``unfinished`` leaves.
    ``done``: subtrees finished by an earlier session (index -> Subtree).
    ``on_subtree(paving)`` is called after each subtree finishes (checkpoints,
    progress).  ``expect_frontier(paths)`` may raise if a resumed run's
    frontier is not the checkpoint's.
    """
    start = time.monotonic()
    executor = executor or Serial()
    depths = depths_for(root, eps)
    problem = spec.build()
    _BUILT.clear()
    _BUILT[spec] = problem                         # this process's searches reuse it too
    units = max(MIN_UNITS, UNITS_PER_WORKER * getattr(executor, "workers", 1))
    leaves, nodes, boxes = cut_frontier(problem, root, depths, units)
    if expect_frontier is not None:
        expect_frontier([n.box.path for n in nodes])
    subtrees = [Subtree(n) for n in nodes]
    for i, st in (done or {}).items():
        subtrees[i].leaves, subtrees[i].boxes, subtrees[i].stopped_early = st.leaves, st.boxes, st.stopped_early
    paving = Paving(leaves, boxes, subtrees)
    deadline = None if time_limit is None else time.time() + max(0.0, time_limit)
    pending = [i for i, st in enumerate(subtrees) if st.leaves is None]
    share = None
    if max_boxes is not None:
        spent = boxes + sum(st.boxes for st in subtrees if st.leaves is not None)
        share = max(1, (max_boxes - spent) // max(1, len(pending)))

    def record(i, result):
        st = subtrees[i]
        st.leaves, st.boxes, st.stopped_early = result
        paving.stopped_early = paving.stopped_early or st.stopped_early
        if on_subtree is not None:
            on_subtree(paving)

    if isinstance(executor, Serial):
        for i in pending:
            record(i, search(problem, subtrees[i].node, depths, deadline, share))
    else:
        futures = {executor.submit(search_subtree, spec, subtrees[i].node, depths, deadline, share): i
                   for i in pending}
        with few_collections():   # the workers' leaves are unpickled here, tens of thousands of objects each
            for fut in as_completed(executor, futures):
                record(futures[fut], fut.result())
    paving.leaves = list(leaves)
    for st in subtrees:
        paving.leaves += st.leaves
        paving.boxes += st.boxes
    tree_order(paving.leaves)
    paving.seconds = time.monotonic() - start
    return paving


def tree_order(leaves: list) -> list:
    """Sort leaves, in place, into depth-first order of the bisection tree (lower halves first)."""
    leaves.sort(key=lambda lf: path_key(lf.box.path))
    return leaves


def path_key(path: str) -> tuple:
    """Depth-first order of the bisection tree: lower halves first."""
    return tuple(0 if ch.islower() else 1 for ch in path), path
