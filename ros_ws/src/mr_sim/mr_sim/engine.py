"""The offline engine: a graph's blocks wired in-process with the graph's schedule (DESIGN 2).

The graph is fired on its schedule (:mod:`mr_sim.dataflow`, DESIGN 4), exactly as the lockstep ROS
graph fires it, so one scenario gives the same numbers both ways: in each step k the blocks' direct-
feedthrough outputs (the damper force from the plant's x_k, the plant's accelerations with that force)
are computed in the schedule's order, then every block advances over [t_k, t_k+1] and its sampled
outputs give step k+1 (initial tokens at t0).  The run ends at
the scenario's duration or when the plant block reports ``finished`` (e.g. tyre lift-off).  Blocks are
vectorised: ``simulate(..., batch={"controller": {"I_max": np.linspace(0, 1, 1000)}})`` runs a
thousand configurations as one batch.  Histories are kept only for the topics asked for
(``keep``); metrics are streamed, so memory scales with the batch, not the duration.

The graph is any :class:`mr_sim.graph.GraphLike` (a :class:`mr_sim.graph.Graph`, or a scenario of
``mr_bringup``): the engine imports no model package and no rclpy, so any package can run blocks on
it.  :func:`simulate` is :func:`build_blocks` then :func:`run`; a caller that wants to read the blocks'
own state during or after the run (e.g. where each drop of a batch ended) calls the two itself.

When every block has a compiled kernel (:mod:`mr_core.kernels`, numba) the same loop runs
compiled (:mod:`mr_sim.compiled_loop`), tens of times faster at small batches; a pacer that can end the
run (``finished``) ends the compiled loop too if it exposes its per-element flags
(:meth:`~mr_core.block.Block.running_flags`, e.g. the drop test at lift-off).  Otherwise -- a block
without a kernel, an ``observe`` callback, or a pacer that ends the run through ``finished`` only (e.g. the
strut test machine) -- the Python loop runs, and it fires every block that has kernels through them (its output
kernel for ``output``, its step kernel for ``step``, on float64 contiguous ``(n,)`` arrays as the compiled
loop and the nodes call kernels) and the others through numpy; the blocks' state arrays are shared with
their kernels, so what the blocks expose (e.g. the strut's pressures to an observer) is current.
``backend = "numpy"`` (or kernels disabled, ``MRS_NUMBA=0``) runs the Python loop on every block's numpy
``output`` and ``step``.  ``SimResult.backend`` names the loop ("compiled" or "numpy", the Python one) and
``SimResult.kernel_nodes`` the nodes the Python loop fired through their kernels.  All give the same
numbers to rounding (tests/test_kernels.py, tests/test_kernel_contract.py).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from mr_core import kernels as mr_kernels
from mr_core import topics
from mr_core.block import Block, ParameterError, as_batch, batch_size
from mr_sim import compiled_loop
from mr_sim.dataflow import Schedule, schedule_of
from mr_sim.graph import GraphLike, wired
from mr_sim.metrics import StreamingMetrics


@dataclass
class SimResult:
    steps: int
    h: float
    metrics: dict
    series: dict[str, np.ndarray] = field(default_factory=dict)
    backend: str = "numpy"  # the loop that ran: "compiled" (numba kernels) or "numpy" (the Python loop)
    schedule: Schedule | None = None  # the exchange schedule the run used
    kernel_nodes: tuple[str, ...] = ()  # nodes the Python loop fired through their compiled kernels

    def frames(self, graph: GraphLike) -> dict[str, str]:
        """frame_id of each stamped topic: the node that publishes it."""
        return {t: name for name, spec in graph.nodes.items() for t in wired(spec).outputs}


def build_blocks(graph: GraphLike, batch: dict | None = None) -> tuple[dict[str, Block], dict, int]:
    """Reset every block of the graph; ``batch`` maps node -> {param: array} overrides.

    Returns the blocks, the bus of initial tokens and the batch size.
    """
    batch = batch or {}
    unknown = set(batch) - set(graph.nodes)
    if unknown:
        raise ParameterError(f"batch overrides for unknown node(s) {', '.join(sorted(unknown))}")
    merged = {name: {**spec.params, **batch.get(name, {})} for name, spec in graph.nodes.items()}
    n = batch_size({f"{a}.{b}": np.asarray(v) for a, p in batch.items() for b, v in p.items()
                    if np.ndim(v) == 1})
    blocks, bus, owner = {}, {}, {}
    for name, spec in graph.nodes.items():
        block, node = spec.block_cls(), wired(spec)
        params = {k: v for k, v in merged[name].items() if k in {s.name for s in block.PARAMS}}
        out = block.reset(params, n)
        blocks[name] = block
        for t, v in out.items():
            if node.wire(t) in owner:
                raise ParameterError(f"graph: nodes '{owner[node.wire(t)]}' and '{name}' both publish {node.wire(t)}; "
                                     "allowed: one publisher per topic (remap one of them)")
            owner[node.wire(t)] = name
            bus[node.wire(t)] = np.broadcast_to(v, (n,))
    for name, block in blocks.items():
        node = wired(graph.nodes[name])
        missing = [w for t, w in zip(block.INPUTS, node.inputs) if w not in bus and t not in block.OPTIONAL]
        if missing:
            raise ParameterError(f"graph: node '{name}' ({type(block).__name__}) reads {', '.join(missing)}, which no "
                                 f"node publishes; the graph publishes {', '.join(bus)}")
    return blocks, bus, n


def simulate(graph: GraphLike, batch: dict | None = None, keep: Iterable[str] | None = "all",
             progress: Callable[[int, int], None] | None = None,
             observe: Callable[[int, dict], None] | None = None, backend: str = "auto") -> SimResult:
    """Run the graph offline.

    ``keep``: "all", None or a list of topics to keep histories of; ``observe(k, bus)`` is called
    with the messages of every step k (for streamed statistics); ``progress(k, steps)`` about
    a hundred times per run; ``backend``: "auto" (compiled where possible) or "numpy".
    """
    blocks, bus, n = build_blocks(graph, batch)
    return run(graph, blocks, bus, n, keep, progress, observe, backend, schedule_of(graph, batch))


def run(graph: GraphLike, blocks: dict[str, Block], bus: dict, n: int, keep: Iterable[str] | None = "all",
        progress: Callable[[int, int], None] | None = None,
        observe: Callable[[int, dict], None] | None = None, backend: str = "auto",
        schedule: Schedule | None = None) -> SimResult:
    """Run ``blocks`` (as :func:`build_blocks` made them for ``graph``) from their outputs at t0, ``bus``.

    Runs steps 0..``graph.steps``, or until the pacer block's ``finished`` turns true (e.g. tyre
    lift-off); the blocks are advanced in place.  ``observe(k, bus)`` sees the samples of step k with
    every block's state at t_k.  The streamed metrics get the pacer's
    :meth:`~mr_core.block.Block.metric_context` (e.g. the plant's static tyre load).  ``schedule``: the
    graph's (:func:`mr_sim.dataflow.schedule_of`, derived from the blocks when not given).  Other arguments as
    :func:`simulate`.
    """
    if backend not in ("auto", "numpy"):
        raise ValueError(f"backend = {backend!r} is invalid; allowed: 'auto' or 'numpy'")
    steps, h = graph.steps, graph.h
    names = list(bus) if keep == "all" else list(keep or ())
    unknown = sorted(set(names) - set(bus))
    if unknown:
        raise ValueError(f"keep: unknown topic(s) {', '.join(unknown)}; the graph's topics: {', '.join(bus)}")
    pacer = next(blocks[name] for name, spec in graph.nodes.items() if spec.role == "pacer")
    metrics = StreamingMetrics(h, graph.skip_s, n, topics=bus, context=pacer.metric_context())
    if schedule is None:
        schedule = schedule_of(graph, {name: b.params for name, b in blocks.items()})
    kernels = None
    running = pacer.running_flags()  # a pacer that ends the run in the compiled loop too (e.g. the drop test)
    if backend == "auto" and observe is None and (not hasattr(pacer, "finished") or running is not None):
        kernels = compiled_loop.kernels_of(blocks, schedule, h)
    calls = {}
    if kernels is not None:
        series = compiled_loop.run(blocks, schedule, kernels, bus, n, steps, h, metrics, names, progress, running)
        steps = metrics.k - 1
    else:
        if backend == "auto" and mr_kernels.ENABLED:
            calls = {name: c for name, c in ((name, _kernel_calls(b, h, n)) for name, b in blocks.items()) if c}
        steps, series = _python_loop(blocks, schedule, bus, n, steps, h, metrics, names, pacer, progress, observe,
                                     calls)
    if keep == "all":
        series[topics.CLOCK_TOPIC] = np.arange(steps + 1) * h
    if n == 1:
        series = {t: v.reshape(-1) for t, v in series.items()}
    return SimResult(steps=steps, h=h, metrics=metrics.result(), series=series,
                     backend="numpy" if kernels is None else "compiled", schedule=schedule, kernel_nodes=tuple(calls))


def _kernel_calls(block: Block, h: float, n: int) -> tuple[Callable, Callable] | None:
    """``(output, step)`` of ``block`` through its compiled kernels, as the Python loop calls a block's own, or
    ``None`` if it lacks one it needs.

    Inputs are copied into float64 contiguous ``(n,)`` arrays and every call writes fresh output arrays (the
    bus of step k stays as it was while the others read it), as the compiled loop and the nodes call kernels:
    the output kernel writes the feedthrough outputs, the step kernel the sampled ones.
    """
    step_kernel = block.kernel(h)
    output_kernel = block.output_kernel(h) if block.feedthrough else None
    if step_kernel is None or (block.feedthrough and output_kernel is None):
        return None
    ins = tuple(np.zeros(n) for _ in block.INPUTS)
    pairs = tuple(zip(ins, block.INPUTS))
    sampled = tuple(t for t in block.OUTPUTS if t not in block.feedthrough)

    def fire(kernel, topics_out):
        fn, state = kernel.fn.compiled, kernel.state

        def call(inputs: dict, h: float) -> dict:
            for arr, t in pairs:
                arr[:] = inputs[t]
            outs = tuple(np.empty(n) for _ in topics_out)
            fn(state, ins, outs, h)
            return dict(zip(topics_out, outs))
        return call
    return (fire(output_kernel, block.feedthrough) if output_kernel is not None else block.output,
            fire(step_kernel, sampled))


def _python_loop(blocks, schedule, bus, n, steps, h, metrics, names, pacer, progress, observe, calls):
    """The Python loop of :func:`simulate`: returns the steps taken and the histories of ``names``.

    ``bus`` holds the samples of step k; ``held`` the samples of step k-1 of the topics that hold a token
    (at step 0 their publishers' outputs at rest), which their readers get instead.  ``calls`` maps nodes to
    their compiled ``(output, step)`` (:func:`_kernel_calls`); the other blocks fire through numpy.
    """
    series = {t: np.empty((steps + 1, n)) for t in names}
    bus = dict(bus)
    held = {e.topic: bus[e.topic] for e in schedule.tokens}
    fixed = {t: np.full(n, v) for f in schedule.fixed.values() for t, v in f.items()}

    def sources(name):
        """The block's calls, its inputs as (block topic, graph topic, where the sample is), its outputs' graph
        topics by block topic."""
        delayed, wire = set(schedule.delayed_inputs(name)), lambda t: schedule.wire(name, t)
        output, step = calls.get(name, (blocks[name].output, blocks[name].step))
        wires = [(t, wire(t), fixed if wire(t) in schedule.fixed.get(name, {}) else held if wire(t) in delayed
                  else bus) for t in blocks[name].INPUTS]
        return output, step, wires, {t: wire(t) for t in blocks[name].OUTPUTS}

    evaluations = []
    for name, outs in schedule.order:
        output, _, wires, graph_of = sources(name)
        evaluations.append((output, wires, [(t, graph_of[t]) for t in blocks[name].OUTPUTS if graph_of[t] in outs]))
    stepping = [sources(name)[1:] for name in schedule.nodes]
    every = max(1, steps // 100)
    for k in range(steps + 1):
        last = k == steps or getattr(pacer, "finished", False)  # duration reached, or the plant ended the run
        for output, wires, outs in evaluations:
            out = output({t: src[w] for t, w, src in wires}, h)
            bus.update({w: as_batch(out[t], n) for t, w in outs})
        for t in names:
            series[t][k] = bus[t]
        metrics.update(bus)
        if observe is not None:
            observe(k, bus)
        if last:
            steps = k
            series = {t: v[: k + 1] for t, v in series.items()}
            break
        new = {}
        for step, wires, graph_of in stepping:
            new.update({graph_of[t]: v for t, v in step({t: src[w] for t, w, src in wires}, h).items()})
        held.update({t: bus[t] for t in held})
        bus.update({t: as_batch(v, n) for t, v in new.items()})
        if progress and (k + 1) % every == 0:
            progress(k + 1, steps)
    return steps, series
