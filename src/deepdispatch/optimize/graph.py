"""The time-expanded graph of the exact optimiser (:mod:`deepdispatch.optimize.flow`).

One node per reachable (step t, vertiport k, energy bought so far g) and one arc per move
(wait, recharge, flight, and the source arcs of the initial placement): the part of the
flow model that :mod:`deepdispatch.optimize.flow` (the model and its solution) and
:mod:`deepdispatch.optimize.start` (a plan as a flow) both read.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deepdispatch.dynamics import BATTERY_TOL_KWH
from deepdispatch.instance import Instance
from deepdispatch.optimize.discretise import route_energy_kwh
from deepdispatch.optimize.result import OptimizeError

__all__ = ["WAIT_ARC", "RECHARGE_ARC", "FLIGHT_ARC", "SOURCE_ARC", "ENERGY_KEY_DECIMALS",
           "DEFAULT_MAX_ARCS", "Graph", "build_graph"]

WAIT_ARC, RECHARGE_ARC, FLIGHT_ARC, SOURCE_ARC = 0, 1, 2, 3
ENERGY_KEY_DECIMALS = 6  # g values equal to 1e-6 kWh are one state (exact mode)
DEFAULT_MAX_ARCS = 3_000_000  # refuse larger graphs instead of running out of memory


@dataclass(frozen=True)
class Graph:
    """The time-expanded energy-state graph. Node arrays (n_nodes,), arc arrays (n_arcs,).

    node_t/node_k/node_g: step, vertiport id, energy used (kWh, as modelled);
    arc_kind: WAIT_ARC/RECHARGE_ARC/FLIGHT_ARC/SOURCE_ARC; arc_tail: node id (-1 for
    source arcs); arc_head: node id; arc_t: step of the move (-1 for source arcs);
    arc_cost: dollars paid (operating or charging cost); arc_dest: head vertiport.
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
        return int(self.node_t.size)

    @property
    def n_arcs(self) -> int:
        return int(self.arc_kind.size)

    def energy_states(self) -> int:
        """Largest number of energy states at one (t, vertiport)."""
        key = self.node_t * (self.node_k.max() + 1) + self.node_k
        return int(np.bincount(key).max())


def build_graph(
    inst: Instance,
    energy_step_kwh: float | None = None,
    rounding: str = "up",
    max_arcs: int = DEFAULT_MAX_ARCS,
) -> Graph:
    """Enumerate the reachable (t, k, g) nodes and the arcs between them.

    ``energy_step_kwh``: None for the exact model, else the discretisation step (kWh) with
    flight energies rounded ``rounding`` ("up" conservative, "down" optimistic; see
    :mod:`deepdispatch.optimize.discretise`).
    Raises :class:`OptimizeError` when the graph would exceed ``max_arcs`` arcs.
    """
    M, T = inst.M, inst.T
    bmax = inst.battery_kwh
    energy = route_energy_kwh(inst, energy_step_kwh, rounding)
    op_cost = inst.cost_per_seat_mile * inst.seats * inst.miles
    out_routes = [[int(k) for k in np.nonzero(inst.feasible[j])[0]] for j in range(M + 1)]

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
