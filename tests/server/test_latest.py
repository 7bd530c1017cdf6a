"""The latest-wins worker: requests that wait while one is worked on replace each other."""

from __future__ import annotations

import threading

from app.server.latest import Latest


def test_newest_request_wins_and_stale_ones_are_dropped():
    started, release = threading.Event(), threading.Event()
    handled: list[int] = []

    def slow(request: int) -> None:  # a solver that is busy until told to finish
        handled.append(request)
        started.set()
        release.wait(5)

    worker = Latest(slow)
    try:
        worker.submit(1)
        assert started.wait(5)  # the worker is on request 1
        for request in (2, 3, 4, 5):  # arrive while it is busy: only the newest waits
            worker.submit(request)
        release.set()
        assert worker.wait_idle(5)
        assert handled == [1, 5]
        assert (worker.done, worker.dropped) == (2, 3)
        worker.submit(6)  # an idle worker takes the next request at once
        assert worker.wait_idle(5)
        assert handled == [1, 5, 6]
    finally:
        worker.close()


def test_a_failing_request_does_not_stop_the_worker():
    handled: list[int] = []

    def work(request: int) -> None:
        if request == 1:
            raise RuntimeError("boom")
        handled.append(request)

    worker = Latest(work)
    try:
        worker.submit(1)
        assert worker.wait_idle(5)
        worker.submit(2)
        assert worker.wait_idle(5)
        assert handled == [2] and worker.done == 2
    finally:
        worker.close()


def test_work_can_ask_whether_a_newer_request_waits():
    """``newer(timeout)`` from within ``work``: true as soon as a request arrives, false
    when none came in the time (the collision watch's "has the pose stayed?")."""
    answers: list[tuple[int, bool]] = []
    asked = threading.Event()

    def work(request: int) -> None:
        asked.set()
        answers.append((request, worker.newer(5.0 if request == 1 else 0.05)))

    worker = Latest(work)
    try:
        worker.submit(1)
        assert asked.wait(5)
        worker.submit(2)  # arrives while request 1 waits in newer(): it answers at once
        assert worker.wait_idle(5)
        assert answers == [(1, True), (2, False)]  # nothing came after 2 in 50 ms
    finally:
        worker.close()
