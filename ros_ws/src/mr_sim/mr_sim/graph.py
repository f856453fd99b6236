"""What the engine runs: blocks, their parameters and roles, wired by topic name (DESIGN 2 and 4).

The engine needs no scenario file and no registry: a :class:`Graph` names each node's block class,
parameters and role, and the wiring follows from the blocks' ``INPUTS``/``OUTPUTS`` (a topic is
published by one block and read by any), renamed where a node's ``remap`` says so (block topic -> graph
topic, as ROS remapping renames a node's topics: :func:`mr_core.block.check_remap`).  ``mr_bringup``'s
scenarios are graphs of this shape too
(any object with these attributes will do), so the ROS runner and the offline engine run the same
description::

    from mr_sim.graph import Graph, Node
    graph = Graph({"plant": Node(DropTest, {"m": 500.0}, "pacer"), "strut": Node(OleoStrut, {}, "element")},
                  h=5e-5, steps=20000)
    result = mr_sim.engine.simulate(graph)
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol

from mr_core.block import Block, check_remap

#: Roles in the exchange schedule: a *pacer* (the plant: it sets the clock and may end the run), a *source*
#: (an excitation, one sample ahead) and *elements* (everything else).
ROLES = ("pacer", "source", "element")


class NodeLike(Protocol):
    block_cls: type[Block]
    params: dict
    role: str
    remap: Mapping[str, str]  # block topic -> graph topic (only the renamed ones)


class GraphLike(Protocol):
    nodes: Mapping[str, NodeLike]
    h: float
    steps: int
    skip_s: float


class Wired:
    """The graph names of a node's topics, from its ``block_cls`` and ``remap`` (for :class:`Node` and the
    scenarios' node specs alike)."""

    block_cls: type[Block]
    remap: Mapping[str, str]

    def wire(self, topic: str) -> str:
        """The graph topic of the block's ``topic``."""
        return self.remap.get(topic, topic)

    @property
    def inputs(self) -> tuple[str, ...]:
        """The block's inputs by their graph names."""
        return tuple(self.wire(t) for t in self.block_cls.INPUTS)

    @property
    def outputs(self) -> tuple[str, ...]:
        """The block's outputs by their graph names."""
        return tuple(self.wire(t) for t in self.block_cls.OUTPUTS)


@dataclass(frozen=True)
class Node(Wired):
    """One node: its block class, parameters (validated by the block's ``reset``), role and topic remapping."""

    block_cls: type[Block]
    params: dict = field(default_factory=dict)
    role: str = "element"
    remap: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise ValueError(f"node role {self.role!r} is invalid; allowed: {', '.join(ROLES)}")
        object.__setattr__(self, "remap", check_remap(self.block_cls, self.remap, "graph node"))


def wired(spec: NodeLike) -> Wired:
    """``spec`` as a :class:`Wired` (a node-like object without ``remap`` keeps its block's names)."""
    return spec if isinstance(spec, Wired) else Node(spec.block_cls, role=spec.role, remap=getattr(spec, "remap", {}))


@dataclass(frozen=True)
class Graph:
    """Nodes by name, the step ``h`` [s], the number of ``steps`` and the metrics' start-up skip [s]."""

    nodes: dict[str, Node]
    h: float
    steps: int
    skip_s: float = 0.0

    def __post_init__(self) -> None:
        if not self.h > 0:
            raise ValueError(f"graph: h = {self.h!r} s; allowed: > 0")
        if self.steps < 1:
            raise ValueError(f"graph: steps = {self.steps!r}; allowed: >= 1")
        pacers = [n for n, node in self.nodes.items() if node.role == "pacer"]
        if len(pacers) != 1:
            raise ValueError(f"graph: {len(pacers)} pacer nodes ({', '.join(pacers) or 'none'}); allowed: exactly one")
