"""Shared helpers of the benchmarks: figures printed as they come, all written to bench/results.json."""

from __future__ import annotations

import json
import pathlib
import sys

RESULTS = pathlib.Path(__file__).resolve().parent / "results.json"


def report(results: dict, key: str, value, text: str) -> None:
    """Record one figure and print it (stderr, so ``--json`` keeps stdout for the JSON)."""
    results[key] = value
    print(f"  {text}", file=sys.stderr, flush=True)


def save(results: dict) -> None:
    old = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    RESULTS.write_text(json.dumps({**old, **results}, indent=1, sort_keys=True))
