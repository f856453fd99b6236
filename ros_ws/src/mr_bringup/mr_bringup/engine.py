"""The offline engine: the graph's blocks wired in-process with the graph's schedule (DESIGN 2).

Every block is a Jacobi element (output k+1 from input k; initial tokens at t0), exactly as the
lockstep ROS graph fires them, so one scenario gives the same numbers both ways.  The run ends at
the scenario's duration or when the plant block reports ``finished`` (e.g. tyre lift-off).  Blocks are
vectorised: ``simulate(..., batch={"controller": {"I_max": np.linspace(0, 1, 1000)}})`` runs a
thousand configurations as one batch.  Histories are kept only for the topics asked for
(``keep``); metrics are streamed, so memory scales with the batch, not the duration.

When every block has a compiled kernel (:mod:`mr_core.kernels`, numba) the same loop runs
compiled (:mod:`mr_bringup.compiled_loop`), tens of times faster at small batches; ``backend =
"numpy"`` forces the Python loop (it is also used with ``observe`` and for blocks without
kernels).  Both give the same numbers to rounding (tests/test_kernels.py).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from mr_analysis.metrics import StreamingMetrics
from mr_bringup import compiled_loop
from mr_bringup.scenario import Scenario
from mr_core import topics
from mr_core.block import Block, ParameterError, batch_size


@dataclass
class SimResult:
    steps: int
    h: float
    metrics: dict
    series: dict[str, np.ndarray] = field(default_factory=dict)
    backend: str = "numpy"  # the loop that ran: "compiled" (numba kernels) or "numpy"

    def frames(self, scenario: Scenario) -> dict[str, str]:
        """frame_id of each stamped topic: the node that publishes it."""
        return {t: name for name, spec in scenario.nodes.items() for t in spec.block_cls.OUTPUTS}


def build_blocks(scenario: Scenario, batch: dict | None = None) -> tuple[dict[str, Block], dict, int]:
    """Reset every block of the scenario; ``batch`` maps node -> {param: array} overrides.

    Returns the blocks, the bus of initial tokens and the batch size.
    """
    batch = batch or {}
    unknown = set(batch) - set(scenario.nodes)
    if unknown:
        raise ParameterError(f"batch overrides for unknown node(s) {', '.join(sorted(unknown))}")
    merged = {name: {**spec.params, **batch.get(name, {})} for name, spec in scenario.nodes.items()}
    n = batch_size({f"{a}.{b}": np.asarray(v) for a, p in batch.items() for b, v in p.items()
                    if np.ndim(v) == 1})
    blocks, bus = {}, {}
    for name, spec in scenario.nodes.items():
        block = spec.block_cls()
        params = {k: v for k, v in merged[name].items() if k in {s.name for s in block.PARAMS}}
        out = block.reset(params, n)
        blocks[name] = block
        bus.update({t: np.broadcast_to(v, (n,)) for t, v in out.items()})
    return blocks, bus, n


def simulate(scenario: Scenario, batch: dict | None = None, keep: Iterable[str] | None = "all",
             progress: Callable[[int, int], None] | None = None,
             observe: Callable[[int, dict], None] | None = None, backend: str = "auto") -> SimResult:
    """Run the scenario offline.

    ``keep``: "all", None or a list of topics to keep histories of; ``observe(k, bus)`` is called
    with the messages of every step k (for streamed statistics); ``progress(k, steps)`` about
    a hundred times per run; ``backend``: "auto" (compiled where possible) or "numpy".
    """
    if backend not in ("auto", "numpy"):
        raise ValueError(f"backend = {backend!r} is invalid; allowed: 'auto' or 'numpy'")
    blocks, bus, n = build_blocks(scenario, batch)
    steps, h = scenario.steps, scenario.h
    names = list(bus) if keep == "all" else list(keep or ())
    unknown = sorted(set(names) - set(bus))
    if unknown:
        raise ValueError(f"keep: unknown topic(s) {', '.join(unknown)}; the graph's topics: {', '.join(bus)}")
    metrics = StreamingMetrics(h, scenario.skip_s, n, topics=bus)
    pacer = next(blocks[name] for name, spec in scenario.nodes.items() if spec.role == "pacer")
    kernels = None
    if backend == "auto" and observe is None and not hasattr(pacer, "finished"):
        kernels = compiled_loop.kernels_of(blocks, h)
    if kernels is not None:
        series = compiled_loop.run(blocks, kernels, bus, n, steps, h, metrics, names, progress)
    else:
        steps, series = _python_loop(blocks, bus, n, steps, h, metrics, names, pacer, progress, observe)
    if keep == "all":
        series[topics.CLOCK_TOPIC] = np.arange(steps + 1) * h
    if n == 1:
        series = {t: v.reshape(-1) for t, v in series.items()}
    return SimResult(steps=steps, h=h, metrics=metrics.result(), series=series,
                     backend="numpy" if kernels is None else "compiled")


def _python_loop(blocks, bus, n, steps, h, metrics, names, pacer, progress, observe):
    """The numpy loop of :func:`simulate`: returns the steps taken and the histories of ``names``."""
    series = {t: np.empty((steps + 1, n)) for t in names}
    wiring = [(b, b.INPUTS) for b in blocks.values()]
    every = max(1, steps // 100)
    for k in range(steps + 1):
        for t in names:
            series[t][k] = bus[t]
        metrics.update(bus)
        if observe is not None:
            observe(k, bus)
        if k == steps or getattr(pacer, "finished", False):  # duration reached, or the plant ended the run
            steps = k
            series = {t: v[: k + 1] for t, v in series.items()}
            break
        new = {}
        for block, inputs in wiring:
            new.update(block.step({t: bus[t] for t in inputs}, h))
        bus = {t: np.broadcast_to(v, (n,)) for t, v in new.items()}
        if progress and (k + 1) % every == 0:
            progress(k + 1, steps)
    return steps, series
