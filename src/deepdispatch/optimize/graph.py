"""The time-expanded graph of the exact optimiser (:mod:`deepdispatch.optimize.flow`).

One node per reachable (step t, vertiport k, energy bought so far g) and one arc per move
(wait, recharge, flight, and the source arcs of the initial placement): the part of the
flow model that :mod:`deepdispatch.optimize.flow` (the model and its solution) and
:mod:`deepdispatch.optimize.start` (a plan as a flow) both read.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from deepdispatch.dynamics import BATTERY_TOL_KWH, RECHARGE
from deepdispatch.instance import Instance
from deepdispatch.optimize.discretise import route_energy_kwh
from deepdispatch.optimize.result import OptimizeError

__all__ = ["WAIT_ARC", "RECHARGE_ARC", "FLIGHT_ARC", "SOURCE_ARC", "ENERGY_KEY_DECIMALS",
           "DEFAULT_MAX_ARCS", "Graph", "build_graph", "deal_step"]

WAIT_ARC, RECHARGE_ARC, FLIGHT_ARC, SOURCE_ARC = 0, 1, 2, 3
ENERGY_KEY_DECIMALS = 6  # g values equal to 1e-6 kWh are one state (exact mode)
DEFAULT_MAX_ARCS = 3_000_000  # refuse larger graphs instead of running out of memory


@dataclass(frozen=True)
class Graph:
    """The time-expanded energy-state graph. Node arrays (n_nodes,), arc arrays (n_arcs,).

    Attributes
    ----------
    node_t, node_k, node_g : numpy.ndarray
        Step, vertiport id, energy used (kWh, as modelled) of every node.
    arc_kind : numpy.ndarray
        WAIT_ARC/RECHARGE_ARC/FLIGHT_ARC/SOURCE_ARC.
    arc_tail : numpy.ndarray
        Node id (-1 for source arcs).
    arc_head : numpy.ndarray
        Node id.
    arc_t : numpy.ndarray
        Step of the move (-1 for source arcs).
    arc_from : numpy.ndarray
        Tail vertiport (0 for source arcs).
    arc_dest : numpy.ndarray
        Head vertiport.
    arc_cost : numpy.ndarray
        Dollars paid (operating or charging cost).
    energy_step_kwh : float or None
        The discretisation step (kWh); None for the exact graph.
    rounding : str or None
        The rounding of flight energies ("up" or "down"); None for the exact graph.
    n_nodes : int
        Number of nodes.
    n_arcs : int
        Number of arcs.
    """

    node_t: np.ndarray
    node_k: np.ndarray
    node_g: np.ndarray
    arc_kind: np.ndarray
    arc_tail: np.ndarray
    arc_head: np.ndarray
    arc_t: np.ndarray
    arc_from: np.ndarray
    arc_dest: np.ndarray
    arc_cost: np.ndarray
    energy_step_kwh: float | None
    rounding: str | None = None

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(self.node_t.size)

    @property
    def n_arcs(self) -> int:
        """Number of arcs."""
        return int(self.arc_kind.size)

    def repriced(self, price_per_kwh: np.ndarray) -> Graph:
        """The same graph at other electricity prices: only the recharge arcs' costs change.

        A recharge arc at step t from a node g kWh below full costs g times the price of
        step t, as :func:`build_graph` prices it; no arc or node depends on the prices.

        Parameters
        ----------
        price_per_kwh : numpy.ndarray
            (T,) the price of every step ($/kWh).

        Returns
        -------
        Graph
            The graph with the recharge arcs' costs at these prices.
        """
        price = np.asarray(price_per_kwh, dtype=float)
        cost = self.arc_cost.copy()
        rc = self.arc_kind == RECHARGE_ARC
        cost[rc] = self.node_g[self.arc_tail[rc]] * price[self.arc_t[rc]]
        return replace(self, arc_cost=cost)

    def energy_states(self) -> int:
        """Largest number of energy states at one (t, vertiport).

        Returns
        -------
        int
            The largest number of nodes sharing one (t, vertiport).
        """
        key = self.node_t * (self.node_k.max() + 1) + self.node_k
        return int(np.bincount(key).max())


def build_graph(
    inst: Instance,
    energy_step_kwh: float | None = None,
    rounding: str = "up",
    max_arcs: int = DEFAULT_MAX_ARCS,
) -> Graph:
    """Enumerate the reachable (t, k, g) nodes and the arcs between them.

    Parameters
    ----------
    inst : Instance
        The instance.
    energy_step_kwh : float, optional
        None for the exact model, else the discretisation step (kWh).
    rounding : str
        How flight energies are rounded to the step: "up" conservative, "down" optimistic
        (see :mod:`deepdispatch.optimize.discretise`).
    max_arcs : int
        The largest graph built.

    Returns
    -------
    Graph
        The reachable nodes and their arcs.

    Raises
    ------
    OptimizeError
        When the graph would exceed ``max_arcs`` arcs, or for a bad energy step or rounding.
    """
    M, T = inst.M, inst.T
    bmax = inst.battery_kwh
    energy = route_energy_kwh(inst, energy_step_kwh, rounding)
    op_cost = inst.cost_per_seat_mile * inst.seats * inst.miles
    out_routes = [[int(k) for k in np.nonzero(inst.feasible[j])[0]] for j in range(M + 1)]

    node, (node_t, node_k, node_g) = _node_table()
    arc, arcs = _arc_table()
    kind = arcs[0]

    frontier = []
    for k in range(1, M + 1):
        n = node(0, k, 0.0)
        arc(SOURCE_ARC, -1, n, -1, 0, k, 0.0)
        frontier.append(n)
    for t in range(T):
        nxt: dict[int, None] = {}
        price = float(inst.price_per_kwh[t])
        for n in frontier:
            j, g = node_k[n], node_g[n]
            h = node(t + 1, j, g)
            arc(WAIT_ARC, n, h, t, j, j, 0.0)
            nxt[h] = None
            if g > 0:
                h = node(t + 1, j, 0.0)
                arc(RECHARGE_ARC, n, h, t, j, j, g * price)
                nxt[h] = None
            for k in out_routes[j]:
                if bmax - g >= energy[j, k] - BATTERY_TOL_KWH:
                    h = node(t + 1, k, g + energy[j, k])
                    arc(FLIGHT_ARC, n, h, t, j, k, float(op_cost[j, k]))
                    nxt[h] = None
            if len(kind) > max_arcs:
                raise OptimizeError(
                    f"{inst.source}: the energy-state graph exceeds {max_arcs} arcs at step {t} "
                    f"(energy step {energy_step_kwh} kWh): use a coarser energy_step_kwh "
                    "(see deepdispatch.optimize.discretise) or raise max_arcs"
                )
        frontier = list(nxt)
    return _as_graph((node_t, node_k, node_g), arcs, energy_step_kwh, rounding)


def _node_table() -> tuple[Callable[[int, int, float], int], tuple[list, list, list]]:
    """A node numbering for :func:`build_graph`: ``node(t, k, g)`` gives the id of node
    (t, k, g), a new one the first time (g below 1e-9 is 0; g's equal when rounded to
    ENERGY_KEY_DECIMALS decimals are one node); and the node columns (t, k, g) it fills."""
    node_t: list[int] = []
    node_k: list[int] = []
    node_g: list[float] = []
    index: dict[tuple[int, int, float], int] = {}

    def node(t: int, k: int, g: float) -> int:
        g = 0.0 if g < 1e-9 else g
        key = (t, k, round(g, ENERGY_KEY_DECIMALS))
        n = index.get(key)
        if n is None:
            n = len(node_t)
            index[key] = n
            node_t.append(t)
            node_k.append(k)
            node_g.append(g)
        return n

    return node, (node_t, node_k, node_g)


def _arc_table() -> tuple[Callable[..., None], tuple[list, ...]]:
    """An arc list for :func:`build_graph`: ``arc(kind, tail, head, t, from, dest, cost)``
    appends one arc to the columns (kind, tail, head, t, from, dest, cost) it returns."""
    kind: list[int] = []
    tail: list[int] = []
    head: list[int] = []
    arc_t: list[int] = []
    arc_from: list[int] = []
    arc_dest: list[int] = []
    cost: list[float] = []

    def arc(kd: int, a: int, b: int, t: int, j: int, k: int, c: float) -> None:
        kind.append(kd)
        tail.append(a)
        head.append(b)
        arc_t.append(t)
        arc_from.append(j)
        arc_dest.append(k)
        cost.append(c)

    return arc, (kind, tail, head, arc_t, arc_from, arc_dest, cost)


def _as_graph(nodes: tuple[list, list, list], arcs: tuple[list, ...],
              energy_step_kwh: float | None, rounding: str) -> Graph:
    """The :class:`Graph` of :func:`build_graph`'s node and arc columns."""
    node_t, node_k, node_g = nodes
    kind, tail, head, arc_t, arc_from, arc_dest, cost = arcs
    i64 = np.int64
    return Graph(
        node_t=np.array(node_t, dtype=i64),
        node_k=np.array(node_k, dtype=i64),
        node_g=np.array(node_g, dtype=float),
        arc_kind=np.array(kind, dtype=np.int8),
        arc_tail=np.array(tail, dtype=i64),
        arc_head=np.array(head, dtype=i64),
        arc_t=np.array(arc_t, dtype=i64),
        arc_from=np.array(arc_from, dtype=i64),
        arc_dest=np.array(arc_dest, dtype=i64),
        arc_cost=np.array(cost, dtype=float),
        energy_step_kwh=energy_step_kwh,
        rounding=None if energy_step_kwh is None else rounding,
    )


def deal_step(graph: Graph, t: int, nodes: np.ndarray, flow: np.ndarray,
              arcs: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Deal step t's arc flow onto the aircraft sitting at ``nodes``.

    Aircraft in order take their node's used out-arcs in arc order, one aircraft per unit
    of flow: the one rule by which a solved flow becomes per-aircraft actions, for a
    whole day (:func:`deepdispatch.optimize.decompose.decompose`, step by step) and for one
    re-solve (:meth:`deepdispatch.optimize.resolve.FlowResolver.actions_at`).

    Parameters
    ----------
    graph : Graph
        The graph the flow is of.
    t : int
        The step dealt.
    nodes : numpy.ndarray
        (N,) graph node of every aircraft, all of step t.
    flow : numpy.ndarray
        (n_arcs,) integer arc flow; only the arcs of step t are read.
    arcs : numpy.ndarray, optional
        The arcs of step t with flow > 0, in increasing order (default: found in
        ``flow``; a caller dealing every step of a day passes them so that each step
        does not scan the whole flow).

    Returns
    -------
    actions : numpy.ndarray
        (N,) int64 paper action codes: RECHARGE for a recharge arc, else the arc's head
        vertiport (a wait's is the aircraft's own).
    heads : numpy.ndarray
        (N,) int64 node of every aircraft at step t + 1.

    Raises
    ------
    OptimizeError
        When an aircraft is not at a node of step t, or the flow does not carry it out of
        its node (the flow is not conserved there).
    """
    g = graph
    if arcs is None:
        arcs = np.nonzero((g.arc_t == t) & (flow > 0))[0]
    out: dict[int, list[int]] = {}
    left: dict[int, int] = {}
    for a in arcs:
        out.setdefault(int(g.arc_tail[a]), []).append(int(a))
        left[int(a)] = int(flow[a])
    actions = np.empty(len(nodes), dtype=np.int64)
    heads = np.empty(len(nodes), dtype=np.int64)
    for i, node in enumerate(nodes):
        n = int(node)
        if g.node_t[n] != t:
            raise OptimizeError(f"step {t}: aircraft {i} is at node {n} of step "
                                f"{int(g.node_t[n])}")
        queue = out.get(n, [])
        while queue and left[queue[0]] == 0:
            queue.pop(0)
        if not queue:
            raise OptimizeError(f"step {t}: the flow does not carry aircraft {i} out of its "
                                f"node {n} (it is not conserved there)")
        a = queue[0]
        left[a] -= 1
        actions[i] = RECHARGE if g.arc_kind[a] == RECHARGE_ARC else int(g.arc_dest[a])
        heads[i] = g.arc_head[a]
    return actions, heads
