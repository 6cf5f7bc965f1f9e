"""The README's test command on fresh clones, N times with different Hypothesis seeds (not part of CI).

Each run clones the repository (``git clone`` of the given path: its committed HEAD, or
``--branch``) into a new temporary directory, and runs the README's test command there, the
second ```sh block of README.md exactly as ``.ci/run`` extracts it, with
``--hypothesis-seed=SEED`` appended to its pytest call and ``CI=1`` in the environment (so
the ``ci`` Hypothesis profile of tests/conftest.py: no example database, failures print their
reproduction blob).  Seeds come from one master seed, printed, so the whole series repeats.

    python bench/fresh_clone_runs.py [REPO] [--runs 10] [--master-seed S] [--branch B] [--log FILE]

Writes every run's output to the log (default fresh-clone-runs.log in the current
directory), prints one line per run, a summary, and the command that reproduces the series
and each failing run.  Each run takes about 10 minutes of a 2-core machine.
"""

from __future__ import annotations

import argparse
import os
import random
import re
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def readme_block(readme: str, n: int) -> str:
    """The n-th ```sh fenced block of README.md (1-based), as .ci/run's awk reads it."""
    blocks = re.findall(r"^```sh\n(.*?)^```$", readme, flags=re.S | re.M)
    if len(blocks) < n:
        raise SystemExit(f"README.md: expected at least {n} ```sh blocks, found {len(blocks)}")
    return blocks[n - 1].strip()


def with_seed(test_command: str, seed: int) -> str:
    """The test command with --hypothesis-seed appended to its pytest invocation (the command's last part)."""
    if "pytest" not in test_command.rsplit("&&", 1)[-1]:
        raise SystemExit(f"README.md's test command does not end with its pytest call: {test_command!r}")
    return f"{test_command} --hypothesis-seed={seed}"


def failures(output: str) -> list[str]:
    """pytest's short summary lines of failed or erroring tests."""
    return [line for line in output.splitlines() if line.startswith(("FAILED ", "ERROR "))]


def run_once(repo: str, branch: str | None, seed: int, log) -> tuple[bool, float, list[str], str]:
    with tempfile.TemporaryDirectory(prefix="pcr-fresh-") as tmp:
        clone = Path(tmp) / "clone"
        cmd = ["git", "clone", "-q", *(["--branch", branch] if branch else []), repo, str(clone)]
        subprocess.run(cmd, check=True)
        head = subprocess.run(["git", "-C", str(clone), "rev-parse", "HEAD"], check=True,
                              capture_output=True, text=True).stdout.strip()
        command = with_seed(readme_block((clone / "README.md").read_text(), 2), seed)
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "HYPOTHESIS_PROFILE")}
        env["CI"] = "1"    # the ci Hypothesis profile, as a CI service would choose it
        log.write(f"===== seed {seed}, commit {head}\n+ {command}\n")
        log.flush()
        offset = os.path.getsize(log.name)
        start = time.monotonic()
        proc = subprocess.run(["bash", "-euo", "pipefail", "-c", command], cwd=clone, env=env,
                              stdout=log, stderr=subprocess.STDOUT)   # streamed: the log shows a run in progress
        took = time.monotonic() - start
        log.flush()
        with open(log.name) as read:
            read.seek(offset)
            output = read.read()
        log.write(f"===== seed {seed}: exit {proc.returncode}, {took:.0f} s\n\n")
        log.flush()
        return proc.returncode == 0, took, failures(output), head


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("repo", nargs="?", default=str(ROOT), help="repository to clone (default: this one)")
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--master-seed", type=int, default=None, help="seed of the seeds (default: random)")
    parser.add_argument("--branch", default=None, help="branch to clone (default: the repository's HEAD)")
    parser.add_argument("--log", default="fresh-clone-runs.log")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error("--runs: expected a positive integer")
    master = args.master_seed if args.master_seed is not None else random.SystemRandom().randrange(2**32)
    rng = random.Random(master)
    seeds = [rng.randrange(2**32) for _ in range(args.runs)]
    print(f"{args.runs} fresh clone(s) of {args.repo}, master seed {master}, log {args.log}")
    results = []
    open(args.log, "w").close()
    with open(args.log, "a") as log:      # append mode: the runs' own output lands after what is written
        for n, seed in enumerate(seeds, 1):
            ok, took, failed, head = run_once(args.repo, args.branch, seed, log)
            results.append((seed, ok, failed))
            print(f"run {n}/{args.runs}  seed {seed}  {'pass' if ok else 'FAIL'}  {took:.0f} s  commit {head[:10]}")
            for line in failed:
                print(f"    {line}")
    passed = sum(ok for _, ok, _ in results)
    print(f"\n{passed} of {len(results)} runs passed")
    again = [sys.executable, __file__, args.repo, "--runs", str(args.runs), "--master-seed", str(master)]
    if args.branch:
        again += ["--branch", args.branch]
    print("reproduce the series:  " + shlex.join(again))
    for seed, ok, failed in results:
        if not ok:
            tests = sorted({line.split()[1] for line in failed if len(line.split()) > 1})
            print(f"reproduce seed {seed}:  CI=1 .venv/bin/python -m pytest -q {shlex.join(tests)} --hypothesis-seed={seed}")
    return 0 if passed == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
