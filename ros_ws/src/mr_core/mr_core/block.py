"""The block protocol (DESIGN 2): pure numpy physics and control, no rclpy.

A block is a small state machine vectorised over a leading batch axis::

    outputs0 = block.reset(params, batch)     # every output at t0
    now      = block.output(inputs_k, h)      # its FEEDTHROUGH outputs at t_k, from input k (state unchanged)
    later    = block.step(inputs_k, h)        # integrate [t_k, t_k + h] with input k held,
                                              # return its other outputs at t_k + h

``inputs`` and ``outputs`` are dicts keyed by contract topic names (DESIGN 3, e.g.
``"damper/velocity"``) holding float64 arrays of shape ``(batch,)``.  An output is one of two
kinds (DESIGN 4):

*sampled* (the default)
    sample k+1 comes from the state and input k (:meth:`Block.step`); its value at t0 from
    :meth:`Block.reset` is an *initial token*.  The plant's states, the road, a digital
    controller with its computation delay.
*direct-feedthrough* (listed by :meth:`Block.feedthrough_outputs`)
    sample k comes from the state at t_k and input k (:meth:`Block.output`), then the state
    advances over [t_k, t_k+1] (:meth:`Block.step`).  Physical elements: a damper's force, the
    strut's force, the plant's accelerations (they feel the force of the same instant).  Their
    value at t0 from :meth:`Block.reset` (the output at rest) is what a token on them carries
    where the schedule must put one (:mod:`mr_sim.dataflow`).

The schedule that fires them (order within a step, tokens) is derived from these declarations
in one place, :mod:`mr_sim.dataflow`, for the offline engine and the ROS graph alike, so the
two agree exactly.

Parameters are declared once, as :class:`ParamSpec` tuples on the block class.  The same specs
validate offline parameters (:func:`resolve_params`) and are turned into ROS parameter
descriptors with ranges by the node runtime, so a bad value gives the same message everywhere.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from mr_core import topics


class ParameterError(ValueError):
    """A parameter value that is missing, of the wrong type or outside its allowed range."""


@dataclass(frozen=True)
class ParamSpec:
    """One block parameter: name, default, unit, allowed range and a description.

    ``kind`` is ``"float"``, ``"int"``, ``"bool"`` or ``"str"``.  Numeric parameters carry an
    inclusive range ``[lo, hi]``; string parameters may list their allowed ``choices``.
    ``batchable`` numeric parameters may be given as arrays of shape ``(batch,)`` offline.
    ``runtime`` parameters may be changed while a node runs (e.g. controller gains).  ``path`` string
    parameters name a file; a scenario file's relative paths are taken against its own directory.
    """

    name: str
    default: Any
    description: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    kind: str = "float"
    choices: tuple[str, ...] = ()
    batchable: bool = True
    runtime: bool = False
    path: bool = False  # a file path ("str"): in a scenario file, relative to the file's directory

    def allowed(self) -> str:
        """Human-readable statement of the allowed values."""
        if self.kind == "str":
            return f"one of {', '.join(self.choices)}" if self.choices else "a string"
        if self.kind == "bool":
            return "true or false"
        unit = f" {self.unit}" if self.unit else ""
        return f"a finite {self.kind} in [{self.lo}, {self.hi}]{unit}"

    def check(self, value: Any, owner: str = "") -> Any:
        """Return ``value`` converted to this spec's kind, or raise :class:`ParameterError`."""
        where = f"{owner}: " if owner else ""
        bad = f"{where}parameter '{self.name}' = {value!r} is invalid; allowed: {self.allowed()}"
        if self.kind == "str":
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise ParameterError(bad)
            return value
        if self.kind == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise ParameterError(bad)
            return bool(value)
        if isinstance(value, str):
            hint = " (YAML reads a number like 8.0e6 as text: write 8.0e+6)" if "e" in value.lower() else ""
            raise ParameterError(bad + hint)
        if isinstance(value, (bool, np.bool_)) or value is None:
            raise ParameterError(bad)
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(bad) from None
        if arr.ndim > 1 or (arr.ndim == 1 and not self.batchable) or arr.size == 0:
            raise ParameterError(bad + " (a scalar" + (" or a 1-D batch array" if self.batchable else "") + ")")
        if self.kind == "int" and not np.all(arr == np.round(arr)):
            raise ParameterError(bad)
        lo = -np.inf if self.lo is None else self.lo
        hi = np.inf if self.hi is None else self.hi
        if not np.all(np.isfinite(arr)) or np.any(arr < lo) or np.any(arr > hi):
            raise ParameterError(bad)
        if arr.ndim == 0:
            return int(arr) if self.kind == "int" else float(arr)
        return arr


def did_you_mean(names, choices) -> str:
    """`` (did you mean 'a' or 'b'?)`` with the ``choices`` close to any of ``names`` (one name or several), or ""."""
    names = [names] if isinstance(names, str) else names
    close = list(dict.fromkeys(m for n in names for m in difflib.get_close_matches(n, list(choices), n=3, cutoff=0.6)))
    return f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""


def resolve_params(specs: tuple[ParamSpec, ...], given: Mapping[str, Any] | None, owner: str = "") -> dict:
    """Validate ``given`` against ``specs`` and fill in defaults.

    Unknown names and bad values raise :class:`ParameterError` naming the parameter and what is
    allowed; nothing is applied unless every value is good.
    """
    given = dict(given or {})
    known = {s.name: s for s in specs}
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise ParameterError(
            f"{owner}: unknown parameter(s) {', '.join(unknown)}{did_you_mean(unknown, known)}; known: "
            f"{', '.join(sorted(known))}"
        )
    return {name: spec.check(given.get(name, spec.default), owner) for name, spec in known.items()}


def check_remap(block_cls: type[Block], remap: Mapping[str, str] | None, owner: str = "") -> dict[str, str]:
    """``remap`` (block topic -> graph topic, as ROS remapping renames a node's topics) checked against
    ``block_cls``: every key one of its inputs or outputs, every value a contract topic of the same message type
    (:mod:`mr_core.topics`), no two outputs onto one topic and no input onto an output.  Returns the mapping
    without identities.

    The block keeps its own names; only the graph (the engine's wiring, the node's publishers and subscriptions)
    uses the remapped ones, e.g. ``{"plant/body_velocity": "estimator/body_velocity"}`` has a controller read the
    estimate while the plant's true velocity stays on its own topic."""
    where = f"{owner}: " if owner else ""
    if remap is None:
        return {}
    if not isinstance(remap, Mapping):
        raise ParameterError(f"{where}remap = {remap!r} is invalid; allowed: a mapping from the block's topics to "
                             "graph topics")
    own = (*block_cls.INPUTS, *block_cls.OUTPUTS)
    out = {}
    for mine, theirs in remap.items():
        if mine not in own:
            raise ParameterError(f"{where}remap: '{mine}' is not a topic of {block_cls.NAME}{did_you_mean(mine, own)};"
                                 f" its topics: {', '.join(own)}")
        if not isinstance(theirs, str) or theirs.lstrip("/") not in topics.TOPICS:
            raise ParameterError(f"{where}remap: {mine} -> {theirs!r} is invalid; allowed: a contract topic"
                                 f"{did_you_mean(str(theirs), topics.TOPICS)}")
        theirs = theirs.lstrip("/")
        if topics.msg_type(theirs) != topics.msg_type(mine):
            raise ParameterError(f"{where}remap: {mine} ({topics.msg_type(mine)}) cannot become {theirs} "
                                 f"({topics.msg_type(theirs)}); allowed: a topic of the same message type")
        if theirs != mine:
            out[mine] = theirs
    outs = [out.get(t, t) for t in block_cls.OUTPUTS]
    twice = sorted({t for t in outs if outs.count(t) > 1} | (set(outs) & {out.get(t, t) for t in block_cls.INPUTS}))
    if twice:
        raise ParameterError(f"{where}remap: {block_cls.NAME} would publish {', '.join(twice)} twice or read its own "
                             "output; allowed: one output per graph topic, inputs other than its outputs")
    return out


def batch_size(params: Mapping[str, Any], batch: int | None = None) -> int:
    """The batch size implied by array-valued parameters (and an explicit ``batch``)."""
    sizes = {np.size(v) for v in params.values() if isinstance(v, np.ndarray)}
    if batch is not None:
        sizes.add(int(batch))
    sizes.discard(1)
    if len(sizes) > 1:
        raise ParameterError(f"batched parameters disagree on the batch size: {sorted(sizes)}")
    return sizes.pop() if sizes else 1


def as_batch(value: Any, n: int) -> np.ndarray:
    """``value`` as a float array of shape ``(n,)``: itself when it already is one (no copy), else broadcast
    (read-only).  ``np.broadcast_to`` costs about 30 us a call, which a step at batch size one feels."""
    if type(value) is np.ndarray and value.shape == (n,) and value.dtype == np.float64:
        return value
    return np.broadcast_to(np.asarray(value, dtype=float), (n,))


def clip(x: np.ndarray, lo, hi) -> np.ndarray:
    """``np.clip`` without its dispatch overhead (several us a call on small arrays)."""
    return np.minimum(np.maximum(x, lo), hi)


def column(value: Any, n: int) -> np.ndarray:
    """Broadcast a scalar or ``(n,)`` parameter to a float array of shape ``(n,)``."""
    return np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()


class Block:
    """Base class of every block.

    Subclasses set ``NAME``, ``PARAMS``, ``INPUTS`` and ``OUTPUTS`` and implement
    :meth:`_reset` (which receives validated parameters and the batch size and returns the
    initial outputs) and :meth:`step`.
    """

    NAME: ClassVar[str] = "block"
    PARAMS: ClassVar[tuple[ParamSpec, ...]] = ()
    INPUTS: ClassVar[tuple[str, ...]] = ()
    OUTPUTS: ClassVar[tuple[str, ...]] = ()
    #: Outputs that are direct-feedthrough (sample k from input k); see :meth:`feedthrough_outputs`.
    FEEDTHROUGH: ClassVar[tuple[str, ...]] = ()
    #: The inputs each feedthrough output depends on (an output not listed depends on every input): a plant's
    #: kinematics relative to the road depend on the road only, its accelerations on the damper force too.
    DEPENDS: ClassVar[dict[str, tuple[str, ...]]] = {}
    #: Inputs that may be read one step late (a measured feedback, e.g. the damper force into a controller):
    #: where the schedule may put the token that opens a loop of direct-feedthrough blocks.
    FEEDBACK: ClassVar[tuple[str, ...]] = ()
    #: The commands a commanded element (a damper) responds to, for the scenario's model/strategy check
    #: (:meth:`command_kind`): "none" (it works with no command: passive), "current" (an MR coil current),
    #: "force" (a force demand); () = not checked.
    ACCEPTS: ClassVar[tuple[str, ...]] = ()
    #: Inputs the block can do without: where no node of the graph publishes one, the block reads the value given
    #: here at every step (e.g. the controller's sensor-fault status, "no fault", in a graph without an estimator).
    OPTIONAL: ClassVar[dict[str, float]] = {}

    @classmethod
    def accepts(cls) -> tuple[str, ...]:
        """The commands this block responds to (:attr:`ACCEPTS`)."""
        return cls.ACCEPTS

    @classmethod
    def command_kind(cls, params: Mapping[str, Any]) -> str | None:
        """What a commanding block (a controller) configured with ``params`` commands of the elements reading its
        outputs ("none", "current" or "force", as :attr:`ACCEPTS`); ``None``: not a commanding block."""
        return None

    @classmethod
    def feedthrough_outputs(cls, params: Mapping[str, Any]) -> tuple[str, ...]:
        """The direct-feedthrough outputs with the resolved ``params`` (default :attr:`FEEDTHROUGH`; a
        block whose kind depends on a parameter, e.g. the controller's ``compute_delay_steps``, overrides it)."""
        return cls.FEEDTHROUGH

    @classmethod
    def depends_on(cls, output: str) -> tuple[str, ...]:
        """The inputs that the feedthrough ``output`` is computed from (:attr:`DEPENDS`, else every input)."""
        return cls.DEPENDS.get(output, cls.INPUTS)

    @property
    def feedthrough(self) -> tuple[str, ...]:
        """The direct-feedthrough outputs of this block with its parameters (after :meth:`reset`)."""
        return self.feedthrough_outputs(self.params)

    def __init__(self) -> None:
        self.params: dict = {}
        self.n = 1

    def reset(self, params: Mapping[str, Any] | None = None, batch: int | None = None) -> dict:
        """Validate ``params``, set the state to t0 and return the outputs at t0."""
        resolved = resolve_params(self.PARAMS, params, self.NAME)
        n = batch_size(resolved, batch)
        out = self._reset(resolved, n)
        self.params, self.n = resolved, n
        return out

    def set_runtime_params(self, changes: Mapping[str, Any]) -> None:
        """Change runtime parameters (e.g. gains) without resetting the state.

        All values are validated first; on any error nothing is changed.
        """
        specs = {s.name: s for s in self.PARAMS}
        checked = {}
        for name, value in changes.items():
            spec = specs.get(name)
            if spec is None or not spec.runtime:
                allowed = ", ".join(s.name for s in self.PARAMS if s.runtime) or "none"
                raise ParameterError(
                    f"{self.NAME}: parameter '{name}' cannot change while running; runtime parameters: {allowed}"
                )
            checked[name] = spec.check(value, self.NAME)
        merged = {**self.params, **checked}
        self._apply_runtime(merged)
        self.params = merged

    def _apply_runtime(self, params: dict) -> None:
        """Hook for blocks that cache derived quantities of runtime parameters."""

    def _reset(self, params: dict, n: int) -> dict:
        raise NotImplementedError

    def step(self, inputs: Mapping[str, np.ndarray], h: float) -> dict:
        """Advance the state over [t_k, t_k + h] with input k held; return the sampled outputs at t_k + h."""
        raise NotImplementedError

    def output(self, inputs: Mapping[str, np.ndarray], h: float) -> dict:
        """The direct-feedthrough outputs at t_k from the state at t_k and input k; the state is not changed
        (:meth:`step` with the same inputs follows).  Only blocks with :attr:`feedthrough` outputs implement it."""
        raise NotImplementedError(f"{self.NAME} has no direct-feedthrough outputs")

    def exchange(self, inputs: Mapping[str, np.ndarray], h: float) -> dict:
        """One step as the schedule fires it: the feedthrough outputs at t_k, then the state advanced to
        t_k + h and the sampled outputs at t_k + h, in one dict (for callers that drive a block by hand)."""
        out = self.output(inputs, h) if self.feedthrough else {}
        return {**out, **self.step(inputs, h)}

    def prepare(self, h: float) -> None:
        """Get ready to step with ``h`` (e.g. compile what the step will need), so that the first step of a
        realtime run does no set-up work; the node calls it before its run starts.  Default: nothing."""

    def skip(self, n: int, h: float) -> None:
        """Advance ``n`` steps whose outputs nobody sees: a source's record jumps with a realtime schedule
        that skipped steps (same step index).  The default steps ``n`` times; record sources jump."""
        for _ in range(n):
            self.step({}, h)

    def kernel(self, h: float):
        """The compiled twin of :meth:`step` for the step ``h`` (a :class:`mr_core.kernels.Kernel` writing the
        sampled outputs), or ``None`` when the block has none; the engine asks only when kernels are enabled."""
        return None

    def running_flags(self):
        """For a pacer that can end the run (a ``finished`` property) and has kernels: its ``(n,)`` boolean array,
        true for the batch elements whose run goes on, that its step kernel updates in place; ``finished`` must be
        ``not flags.any()``, which the compiled loop then checks after every step.  ``None`` (the default): only
        the engine's Python loop, through ``finished``, can end the run early."""
        return None

    def metric_context(self) -> dict:
        """What the streamed metrics need to know of this block as the graph's pacer (a plant), after :meth:`reset`:
        ``static_tyre_load`` (N, the static wheel load the dynamic tyre force adds to) and ``travel_limit`` (m, the
        suspension travel at which the end stops engage), each a float or an ``(n,)`` array, either left out when
        the plant has none (:class:`mr_sim.metrics.StreamingMetrics`).  Default: nothing."""
        return {}

    def output_kernel(self, h: float):
        """The compiled twin of :meth:`output` (a :class:`mr_core.kernels.Kernel` writing the feedthrough
        outputs, state unchanged), or ``None``; needed, besides :meth:`kernel`, by a block with feedthrough outputs."""
        return None
