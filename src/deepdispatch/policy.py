"""A dispatcher as a user writes one: the policy interface, loading one by name, playing it.

A **policy** dispatches the fleet of one case step by step. It is built by a *factory*,
``FACTORY(instance, seed) -> policy``, from the case's instance (on sampled days, the mean
day: the forecast) and a seed (None for a method that is not seeded), and it has

- ``reset(placement)``: start a day with the aircraft at ``placement`` ((N,) vertiport
  ids), batteries full;
- ``act(t, location, battery_kwh, demand_t) -> actions``: the joint action of step ``t``
  ((N,) codes: 0 recharge, k fly to or stay at vertiport k, docs/spec.md section 4) from
  the state (locations (N,), batteries (N,) in kWh) and the requests of step ``t``
  (``demand_t``, (M+1, M+1), read-only);
- optionally ``status``: ``"ok"``, or what went wrong on the current day.

The policy never sees a later step's requests: :func:`run_online`, the one runner of every
policy (the pipeline's own online methods included), hands it step t's requests at step
t, and the dynamics (:mod:`deepdispatch.dynamics`) apply its actions; an action that the
rules refuse (a flight the battery cannot cover, a full pad) is changed as they say, so
any policy yields a valid plan.

A policy is named ``MODULE:FACTORY`` (``mypackage.dispatch:make``), MODULE importable
from ``PYTHONPATH`` or the working directory. The pipeline runs a user's policy as a method
of its own (config ``custom_methods``, ``docs/extending.md``); ``deepdispatch evaluate
--policy MODULE:FACTORY`` scores one on a case or on sampled days.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from deepdispatch.baselines import rollout
from deepdispatch.dynamics import Trajectory
from deepdispatch.instance import Instance

__all__ = ["Policy", "PolicyFactory", "POLICY_PATTERN", "OnlineRun", "run_online", "play_case",
           "load_factory", "make_policy", "policy_source"]


@runtime_checkable
class Policy(Protocol):
    """A dispatcher of one case (see the module docstring)."""

    def reset(self, placement: np.ndarray) -> None:
        """Start a day with the aircraft at ``placement``, batteries full.

        Parameters
        ----------
        placement : numpy.ndarray
            (N,) vertiport ids.
        """
        ...

    def act(self, t: int, location: np.ndarray, battery_kwh: np.ndarray,
            demand_t: np.ndarray) -> np.ndarray:
        """The joint action of step ``t`` from the state reached and the step's requests.

        Parameters
        ----------
        t : int
            The step.
        location : numpy.ndarray
            (N,) the aircraft's vertiports.
        battery_kwh : numpy.ndarray
            (N,) the aircraft's batteries in kWh.
        demand_t : numpy.ndarray
            (M+1, M+1) the requests of step ``t``, read-only.

        Returns
        -------
        numpy.ndarray
            (N,) codes: 0 recharge, k fly to or stay at vertiport k (docs/spec.md section 4).
        """
        ...


PolicyFactory = Callable[["Instance", "int | None"], Policy]
POLICY_PATTERN = r"^[A-Za-z_][A-Za-z0-9_.]*:[A-Za-z_][A-Za-z0-9_]*$"  # MODULE:FACTORY


def _check_spec(spec: str) -> tuple[str, str]:
    if not isinstance(spec, str) or not re.match(POLICY_PATTERN, spec):
        raise ValueError(f"policy {spec!r}: expected MODULE:FACTORY, e.g. mypackage.dispatch:make")
    cwd = str(Path.cwd())
    if cwd not in sys.path and "" not in sys.path:
        sys.path.append(cwd)  # the working directory, after PYTHONPATH
    module, name = spec.split(":")
    return module, name


def policy_source(spec: str) -> str:
    """The file of the module of policy ``spec``: an input of the runs of the policy, so that
    a change to it reruns them.

    Parameters
    ----------
    spec : str
        The policy's name, ``MODULE:FACTORY``.

    Returns
    -------
    str
        The module's file, relative to the working directory when it is inside it (so that
        a run can move), else absolute.

    Raises
    ------
    ValueError
        When ``spec`` is not of the form ``MODULE:FACTORY`` or the module cannot be found.
    """
    module, _ = _check_spec(spec)
    try:
        found = importlib.util.find_spec(module)
    except (ImportError, ValueError) as exc:
        found, why = None, f" ({exc})"
    else:
        why = ""
    if found is None or not found.origin or not Path(found.origin).is_file():
        raise ValueError(f"policy {spec!r}: module {module!r} not found{why}; it must be "
                         "importable from PYTHONPATH or the working directory")
    path = Path(found.origin).resolve()
    try:
        return str(path.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def load_factory(spec: str) -> PolicyFactory:
    """The factory named ``spec``.

    Parameters
    ----------
    spec : str
        The policy's name, ``MODULE:FACTORY``.

    Returns
    -------
    PolicyFactory
        ``FACTORY`` of ``MODULE``, imported.

    Raises
    ------
    ValueError
        Saying what is wrong: the form, a module that does not import, a missing or
        uncallable name.
    """
    module_name, name = _check_spec(spec)
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"policy {spec!r}: module {module_name!r} does not import ({exc}); it "
                         "must be importable from PYTHONPATH or the working directory") from None
    factory = getattr(module, name, None)
    if factory is None or not callable(factory):
        raise ValueError(f"policy {spec!r}: {module_name} has no callable {name!r}")
    return factory


def make_policy(spec: str, inst: Instance, seed: int | None = None) -> Policy:
    """``FACTORY(inst, seed)`` of the policy named ``spec``, checked to be a :class:`Policy`.

    Parameters
    ----------
    spec : str
        The policy's name, ``MODULE:FACTORY`` (:func:`load_factory`).
    inst : Instance
        The case's instance the policy is built from (on sampled days, the mean day).
    seed : int, optional
        The run's seed; None for a method that is not seeded.

    Returns
    -------
    Policy
        The policy the factory built.

    Raises
    ------
    ValueError
        When the factory cannot be loaded, does not take (instance, seed), or returns
        something that lacks ``reset`` or ``act``.
    """
    factory = load_factory(spec)
    try:
        inspect.signature(factory).bind(inst, seed)
    except TypeError:
        raise ValueError(f"policy {spec!r}: the factory must take (instance, seed)") from None
    policy = factory(inst, seed)
    if not isinstance(policy, Policy):
        raise ValueError(f"policy {spec!r}: the factory returned {type(policy).__name__}, which "
                         "lacks reset(placement) or act(t, location, battery_kwh, demand_t)")
    return policy


@dataclass(frozen=True)
class OnlineRun:
    """One day of one policy.

    Attributes
    ----------
    trajectory : Trajectory
        Its trajectory on the day.
    step_seconds : numpy.ndarray
        The wall-clock seconds of each step's decision, shape (T,).
    status : str
        The policy's status.
    """

    trajectory: Trajectory
    step_seconds: np.ndarray
    status: str

    @property
    def profit(self) -> float:
        """The day's profit in $ (the trajectory's total)."""
        return self.trajectory.total_profit

    @property
    def online_seconds(self) -> float:
        """The seconds of all the day's decisions together."""
        return float(self.step_seconds.sum())


def run_online(day: Instance, policy: Policy, placement: np.ndarray) -> OnlineRun:
    """Run ``policy`` through ``day`` from ``placement``.

    The policy sees step t's requests only at step t (a read-only copy) and the state
    reached by the dynamics; its status is ``policy.status`` after the day (``"ok"`` when
    it has none).

    Parameters
    ----------
    day : Instance
        An instance holding the day's requests: a case's own, or a sampled day's.
    policy : Policy
        The dispatcher; it is reset to ``placement`` first.
    placement : numpy.ndarray
        (N,) vertiport ids the aircraft start at, batteries full.

    Returns
    -------
    OnlineRun
        The day's trajectory, each step's decision seconds and the policy's status.
    """
    loc = np.asarray(placement, dtype=np.int64).copy()
    day.check_placement(loc)
    policy.reset(loc.copy())
    secs: list[float] = []

    def act(t: int, location: np.ndarray, battery_kwh: np.ndarray) -> np.ndarray:
        """The policy's action at step ``t`` on copies of the state, its seconds recorded.

        Parameters
        ----------
        t : int
            The step.
        location : numpy.ndarray
            (N,) the aircraft's vertiports.
        battery_kwh : numpy.ndarray
            (N,) the aircraft's batteries in kWh.

        Returns
        -------
        numpy.ndarray
            (N,) the policy's action codes.
        """
        d_t = np.array(day.demand[t], dtype=np.int64)
        d_t.setflags(write=False)
        t0 = time.perf_counter()
        a = policy.act(t, location.copy(), battery_kwh.copy(), d_t)
        secs.append(time.perf_counter() - t0)
        return a

    traj = rollout(day, loc, act)
    return OnlineRun(trajectory=traj, step_seconds=np.array(secs),
                     status=str(getattr(policy, "status", "ok")))


def play_case(inst: Instance, spec: str, placement: np.ndarray, out_plan: str | Path,
              seed: int | None = None) -> tuple[OnlineRun, float]:
    """Run the policy ``spec`` on the case ``inst`` (its own requests), write its plan and
    replay it, as the pipeline scores a user's method (config ``custom_methods``).

    Parameters
    ----------
    inst : Instance
        The case.
    spec : str
        The policy's name, ``MODULE:FACTORY``.
    placement : numpy.ndarray
        (N,) vertiport ids the aircraft start at.
    out_plan : str or Path
        Where the plan is written (:func:`deepdispatch.plans.write_plan`).
    seed : int, optional
        The seed the policy is built with.

    Returns
    -------
    tuple[OnlineRun, float]
        The run and the replayed profit.

    Raises
    ------
    ValueError
        When the written plan does not replay to the run's profit.
    """
    # plans imports pandas
    from deepdispatch.plans import read_plan, replay_plan, write_plan  # noqa: PLC0415

    run = run_online(inst, make_policy(spec, inst, seed), placement)
    write_plan(out_plan, inst, run.trajectory)
    report = replay_plan(inst, read_plan(out_plan, inst))
    if not report.ok or abs(report.profit - run.profit) >= 0.005:
        raise ValueError(f"{out_plan}: the plan of {spec} does not replay to its profit "
                         f"${run.profit:.2f}:\n{report.summary()}")
    return run, report.profit
