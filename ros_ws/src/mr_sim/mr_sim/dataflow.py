"""The exchange schedule of a graph, derived once from its blocks' declarations (DESIGN 4).

Each output of a block is *sampled* (sample k+1 from input k, an initial token at t0) or
*direct-feedthrough* (sample k from input k; :meth:`mr_core.block.Block.feedthrough_outputs`).
Within a step the graph is then fired Gauss-Seidel: the blocks in :attr:`Schedule.order`, each
one's feedthrough outputs computed from the samples of step k that its predecessors have just
produced, then every block advances over [t_k, t_k+1].  For the quarter car: the plant
publishes x_k, the damper answers F_k from it, the plant integrates [t_k, t_k+1] with F_k held.

Token rules:

* an edge from a sampled output carries one initial token (the output at t0): it never orders
  the blocks within a step;
* an edge from a feedthrough output carries none, unless the schedule puts one there: then the
  reader gets the sample of the step before (at step 0 the publisher's output at rest, its
  :meth:`~mr_core.block.Block.reset` value) and the edge, too, does not order the step;
* every cycle of the graph must keep at least one token.  A cycle of feedthrough edges (an
  algebraic loop) is opened by a token on one of its edges whose reader declares the input as
  :attr:`~mr_core.block.Block.FEEDBACK` (a measured feedback that may be read one step late,
  e.g. ``damper/force`` into a controller with ``compute_delay_steps: 0``); a loop with no such
  edge is refused before the run, naming it (:class:`ScheduleError`).

Topics are the graph's names (a node's ``remap`` renames its block's topics, :class:`mr_sim.graph.Wired`):
:meth:`Schedule.wire` gives a node's graph name of a block topic.  An :attr:`~mr_core.block.Block.OPTIONAL`
input that no node publishes is not wired; its reader gets the block's value for it (:attr:`Schedule.fixed`).

The offline engine (numpy and compiled loops) and the lockstep nodes (their ``lockstep.tokens``
parameter, set by the runner from :meth:`Schedule.tokens_of`) use this one derivation, so the
schedule cannot drift between them.  Pure Python: no rclpy, no model package.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

from mr_core.block import ParameterError, resolve_params
from mr_sim.graph import GraphLike, wired


class ScheduleError(ParameterError):
    """A graph that cannot be scheduled: an algebraic loop with no place for a token."""


@dataclass(frozen=True)
class Edge:
    """``topic`` from ``publisher`` to ``reader``."""

    publisher: str
    topic: str
    reader: str

    def __str__(self) -> str:
        return f"{self.topic} ({self.publisher} -> {self.reader})"


@dataclass(frozen=True)
class Schedule:
    """Where the tokens sit and the order within a step.

    ``order`` is the sequence of evaluations of one step: ``(node, outputs)``, the feedthrough outputs
    of ``node`` that are computed at that point (a block may be evaluated twice, e.g. the plant: its
    road-relative kinematics before the damper, its acceleration after it).  Sampled outputs come from
    every block's step once the evaluations are done.
    """

    order: tuple[tuple[str, tuple[str, ...]], ...]
    nodes: tuple[str, ...]  # every node, in the graph's order
    tokens: tuple[Edge, ...]  # feedthrough edges that hold a token (the reader gets the sample of step k-1)
    loops: tuple[tuple[Edge, ...], ...]  # the algebraic loops that those tokens open, one per token
    wires: Mapping[str, Mapping[str, str]] = field(default_factory=dict)  # node -> {block topic: graph topic}
    fixed: Mapping[str, Mapping[str, float]] = field(default_factory=dict)  # node -> {unwired optional input: value}

    def wire(self, node: str, topic: str) -> str:
        """The graph topic of ``node``'s block topic ``topic``."""
        return self.wires.get(node, {}).get(topic, topic)

    def delayed_inputs(self, node: str) -> tuple[str, ...]:
        """Inputs of ``node`` that hold a token on a feedthrough edge (read one step late)."""
        return tuple(e.topic for e in self.tokens if e.reader == node)

    def tokens_of(self, node: str, at_rest: Mapping[str, float]) -> list[str]:
        """``node``'s ``lockstep.tokens`` parameter: ``"topic=value"`` per delayed input, the value its
        publisher's output at rest (``at_rest``: topic -> value)."""
        return [f"{t}={float(at_rest[t])!r}" for t in self.delayed_inputs(node)]

    def describe(self) -> str:
        """The schedule in words, e.g. for ``mrs sim`` and the docs."""
        steps = [f"{n}({', '.join(outs)})" for n, outs in self.order]
        text = "schedule: " + (" -> ".join(steps) if steps else "no feedthrough") + " ; then every block steps"
        for edge, loop in zip(self.tokens, self.loops):
            text += f" ; token on {edge}, opening the loop {_loop_text(loop)}"
        return text


def schedule_of(graph: GraphLike, batch: Mapping[str, Mapping] | None = None) -> Schedule:
    """The schedule of ``graph`` (with the engine's ``batch`` overrides merged into the parameters)."""
    batch = batch or {}
    blocks, wires = {}, {}
    published = {w for spec in graph.nodes.values() for w in wired(spec).outputs}
    for name, spec in graph.nodes.items():
        cls, node = spec.block_cls, wired(spec)
        names = {s.name for s in cls.PARAMS}
        given = {k: v for k, v in {**spec.params, **batch.get(name, {})}.items() if k in names}
        ft = cls.feedthrough_outputs(resolve_params(cls.PARAMS, given, name))
        w = node.wire
        blocks[name] = (node.inputs, node.outputs, {w(t): tuple(w(d) for d in cls.depends_on(t)) for t in ft},
                        tuple(w(t) for t in cls.FEEDBACK))
        wires[name] = {t: w(t) for t in (*cls.INPUTS, *cls.OUTPUTS)}
    fixed = {name: {w: value for t, value in spec.block_cls.OPTIONAL.items() if (w := wires[name][t]) not in published}
             for name, spec in graph.nodes.items()}
    return replace(derive(blocks), wires=wires, fixed={n: f for n, f in fixed.items() if f})


def derive(blocks: Mapping[str, tuple]) -> Schedule:
    """The schedule of blocks given as ``name -> (inputs, outputs, {feedthrough output: inputs it depends on},
    feedback inputs)``.

    Tokens are placed only where a loop of feedthrough edges needs one, on the first of its edges (in
    the graph's order) whose reader declares the input as feedback; the evaluations are ordered by
    :func:`_evaluations`.
    """
    publisher = {t: name for name, (_, outs, _, _) in blocks.items() for t in outs}
    edges = [Edge(publisher[t], t, name) for name, (ins, _, _, _) in blocks.items() for t in ins
             if t in publisher and t in blocks[publisher[t]][2]]
    vertices = [(name, t) for name, b in blocks.items() for t in b[1] if t in b[2]]
    tokens, loops = [], []
    while True:
        live = [e for e in edges if e not in tokens]
        loop = _find_loop(vertices, _arcs(blocks, live))
        if loop is None:
            break
        opening = [e for e in loop if e.topic in blocks[e.reader][3]]
        if not opening:
            raise ScheduleError(
                f"graph: algebraic loop {_loop_text(loop)}: every block on it is direct-feedthrough and none of "
                "these inputs may hold a token (a block's FEEDBACK inputs); make one element sampled (e.g. "
                "controller.compute_delay_steps: 1) or break the loop")
        tokens.append(opening[0])
        loops.append(tuple(loop))
    order = _evaluations(vertices, _arcs(blocks, [e for e in edges if e not in tokens]))
    return Schedule(order=tuple(order), nodes=tuple(blocks), tokens=tuple(tokens), loops=tuple(loops))


def _arcs(blocks, edges: list[Edge]) -> dict[tuple[str, str], list[tuple[tuple[str, str], Edge]]]:
    """Feedthrough output -> the feedthrough outputs computed from it (and the edge that carries it)."""
    arcs: dict = {}
    for e in edges:
        for u, deps in blocks[e.reader][2].items():
            if e.topic in deps:
                arcs.setdefault((e.publisher, e.topic), []).append(((e.reader, u), e))
    return arcs


def _find_loop(vertices: list, arcs: dict) -> list[Edge] | None:
    """A cycle of the output graph, as the list of edges along it, or None."""
    state: dict = {}  # 1 on the path, 2 done
    path: list[tuple] = []  # (vertex, edge taken from it)

    def visit(v) -> list[Edge] | None:
        state[v] = 1
        for w, e in arcs.get(v, ()):
            if state.get(w) == 1:
                start = next(i for i, (u, _) in enumerate(path + [(v, e)]) if u == w)
                return [edge for _, edge in (path + [(v, e)])[start:]]
            if w not in state:
                path.append((v, e))
                found = visit(w)
                if found:
                    return found
                path.pop()
        state[v] = 2
        return None

    for v in vertices:
        if v not in state:
            found = visit(v)
            if found:
                return found
    return None


def _evaluations(vertices: list, arcs: dict) -> list[tuple[str, tuple[str, ...]]]:
    """The feedthrough outputs in an order where every arc's source comes first, grouped into evaluations (a node
    and the outputs it computes at that point): as few as the arcs allow, so a node whose outputs can all be
    computed at once is evaluated once (the quarter car after its damper); otherwise the graph's order."""
    preds: dict = {v: set() for v in vertices}
    for v, targets in arcs.items():
        for w, _ in targets:
            preds[w].add(v)
    pending, done, order = list(vertices), set(), []
    while pending:
        nodes = list(dict.fromkeys(n for n, _ in pending))
        ready = {n: [v for v in pending if v[0] == n and preds[v] <= done] for n in nodes}
        whole = [n for n in nodes if len(ready[n]) == sum(v[0] == n for v in pending)]
        node = whole[0] if whole else next(n for n in nodes if ready[n])
        order.append((node, tuple(t for _, t in ready[node])))
        done.update(ready[node])
        pending = [v for v in pending if v not in done]
    return order


def _loop_text(loop) -> str:
    return " -> ".join([loop[0].publisher] + [f"[{e.topic}] {e.reader}" for e in loop])
