"""The Snakemake scheduler workaround (deepdispatch.snakemake_compat)."""

from __future__ import annotations

import threading

from deepdispatch.snakemake_compat import single_reevaluation_timer


def _fake_scheduler_cls():
    class FakeScheduler:
        def __init__(self):
            self._open_jobs = threading.Semaphore(0)

        def _schedule_reevalutation(self, delay):  # Snakemake's behaviour: one timer per call
            threading.Timer(delay, lambda: self._open_jobs.release()).start()

    return FakeScheduler


def test_many_requests_give_one_wakeup():
    cls = _fake_scheduler_cls()
    assert single_reevaluation_timer(cls) is True
    s = cls()
    for _ in range(50):  # 50 scheduler passes within one timespan
        s._schedule_reevalutation(0.2)
    assert s._open_jobs.acquire(timeout=10)  # the wake-up comes
    assert not s._open_jobs.acquire(timeout=0.6)  # and only one (unpatched: 50)


def test_an_earlier_request_gets_its_own_timer_and_timers_are_daemons():
    cls = _fake_scheduler_cls()
    single_reevaluation_timer(cls)
    s = cls()
    before = set(threading.enumerate())
    s._schedule_reevalutation(30.0)  # e.g. the queue-input wait
    s._schedule_reevalutation(0.1)  # a rate-limit retry due earlier is not dropped
    new = [t for t in threading.enumerate() if t not in before]
    assert len(new) == 2 and all(t.daemon for t in new)  # daemons never hold up the exit
    assert s._open_jobs.acquire(timeout=10)
    s._schedule_reevalutation(0.1)  # after a wake-up fired, the next request starts a timer
    assert s._open_jobs.acquire(timeout=10)


def test_patch_is_idempotent_and_applies_to_snakemake():
    from snakemake.scheduling.job_scheduler import JobScheduler

    assert single_reevaluation_timer() is True
    patched = JobScheduler._schedule_reevalutation
    assert single_reevaluation_timer() is True
    assert JobScheduler._schedule_reevalutation is patched
    assert patched.__module__ == "deepdispatch.snakemake_compat"


def test_a_scheduler_without_the_method_is_left_alone():
    class Other:
        pass

    assert single_reevaluation_timer(Other) is False
    assert not hasattr(Other, "_schedule_reevalutation")
