"""A workaround for Snakemake's scheduler waking up ever more often (Snakemake >= 8.17).

Snakemake's job scheduler has a job rate limiter (``--max-jobs-per-timespan``, default
``100/1s``). After every pass of its loop that leaves ready jobs waiting, the scheduler
starts a new ``threading.Timer`` that wakes it again one timespan later
(``JobScheduler._schedule_reevalutation``); a finished job also wakes it. So every job
that finishes while others wait starts one more timer chain that never ends while jobs
wait: after k finished jobs the scheduler runs about k passes per second, each over all
ready jobs, and keeps k timer threads alive. Reported upstream as
snakemake/snakemake#3804 (thread exhaustion with 10,000 jobs) and #3744 (the loop runs
more often than the rate limit asks).

Measured when the default run had 253 jobs (about 100 of them ready while the long
training jobs ran): the Snakemake process itself used about 20% of one of the two cores
(12 min 22 s of CPU 55 minutes into a full run), time the training jobs lost. The run has
1,276 jobs now, so more of them wait at a time.

:func:`single_reevaluation_timer` replaces that method so that a scheduler has at most
one pending wake-up timer, due no later than any that was asked for: every rate-limited
retry still happens within one timespan, and the loop still wakes on every finished job.
Its timer is a daemon thread, so it never holds up Snakemake's exit. The workflow applies
it when the Snakefile is parsed (``workflow/rules/common.smk``).
"""

from __future__ import annotations

import threading
import time

__all__ = ["single_reevaluation_timer"]

_MARK = "_deepdispatch_single_timer"


def _schedule_reevaluation_once(self, delay) -> None:
    """Wake the scheduler loop after ``delay`` seconds unless a wake-up is already due by then."""
    lock = self.__dict__.setdefault("_deepdispatch_timer_lock", threading.Lock())
    with lock:
        due = time.monotonic() + float(delay)
        pending = self.__dict__.get("_deepdispatch_timer_due")
        if pending is not None and time.monotonic() < pending <= due:
            return  # the pending timer wakes the loop first; another chain would only add passes
        timer = threading.Timer(float(delay), self._open_jobs.release)
        timer.daemon = True
        self._deepdispatch_timer_due = due
        timer.start()


setattr(_schedule_reevaluation_once, _MARK, True)


def single_reevaluation_timer(scheduler_cls=None) -> bool:
    """Patch Snakemake's ``JobScheduler`` (or ``scheduler_cls``) as the module docstring says.

    Idempotent.

    Parameters
    ----------
    scheduler_cls : type, optional
        The class to patch; None patches ``snakemake.scheduling.job_scheduler.JobScheduler``.

    Returns
    -------
    bool
        True when the method is (now) patched, False when this Snakemake has no such method
        (its scheduler differs; nothing is changed).
    """
    if scheduler_cls is None:
        try:
            # local: about 10 s to import, and only the default needs it; a Snakemake
            # without this module has nothing to patch (the ImportError below)
            from snakemake.scheduling.job_scheduler import JobScheduler as scheduler_cls
        except ImportError:
            return False
    current = getattr(scheduler_cls, "_schedule_reevalutation", None)  # sic: Snakemake's spelling
    if current is None:
        return False
    if getattr(current, _MARK, False):
        return True
    scheduler_cls._schedule_reevalutation = _schedule_reevaluation_once
    return True
