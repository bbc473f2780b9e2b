"""Where the test workers waited: reads the JSON lines of ``pytest --timeline FILE`` (one per
test: worker, test, start, end) and prints, per worker, its busy time, its idle time between
the run's first start and last end, when it finished, and the longest tests.

    make test PYTEST_ARGS="--timeline /tmp/timeline.jsonl"
    .venv/bin/python benchmarks/test_timeline.py /tmp/timeline.jsonl [--top 15]
"""
from __future__ import annotations

import argparse
import json
from collections import defaultdict


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("timeline")
    parser.add_argument("--top", type=int, default=15, help="longest tests to list")
    args = parser.parse_args()
    rows = [json.loads(line) for line in open(args.timeline) if line.strip()]
    if not rows:
        raise SystemExit(f"{args.timeline}: no tests")
    first, last = min(r["start"] for r in rows), max(r["end"] for r in rows)
    by_worker = defaultdict(list)
    for r in rows:
        by_worker[r["worker"]].append(r)
    print(f"{len(rows)} tests, {last - first:.1f} s from the first start to the last end")
    print(f"{'worker':8} {'tests':>6} {'busy s':>8} {'idle s':>8} {'done at s':>10}")
    for worker, tests in sorted(by_worker.items()):
        busy = sum(t["end"] - t["start"] for t in tests)
        done = max(t["end"] for t in tests) - first
        print(f"{worker:8} {len(tests):6d} {busy:8.1f} {last - first - busy:8.1f} {done:10.1f}")
    print(f"\nthe {args.top} longest (setup, call and teardown together):")
    for r in sorted(rows, key=lambda r: r["start"] - r["end"])[:args.top]:
        print(f"{r['end'] - r['start']:7.1f} s  {r['worker']:5} at {r['start'] - first:6.1f} s  {r['test']}")


if __name__ == "__main__":
    main()
