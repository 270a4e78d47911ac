"""The background thread the engine and the diagnostics hand work to (rotor_sim.worker)."""

import os
import signal
import threading
from concurrent.futures import ThreadPoolExecutor

from rotor_sim.worker import Worker


def test_tasks_run_in_order_on_one_named_thread():
    worker = Worker("test-worker")
    done = [worker.submit(lambda k=k: (k, threading.current_thread().name)) for k in range(5)]
    results = [future.result() for future in done]
    assert [k for k, _ in results] == list(range(5))
    assert {name for _, name in results} == {"test-worker_0"}


def test_nothing_is_taken_while_the_interpreter_shuts_down(monkeypatch):
    # The executor then raises "cannot schedule new futures after interpreter shutdown"; a
    # thread still diagnosing got that RuntimeError, not a verdict.
    def refuse(*_args, **_kwargs):
        raise RuntimeError("cannot schedule new futures after interpreter shutdown")

    monkeypatch.setattr(ThreadPoolExecutor, "submit", refuse)
    assert Worker("test-stopped").submit(lambda: 1) is None


def test_a_forked_child_has_a_thread_of_its_own():
    # The parent's thread does not run in a fork: the child's first window hung for ever
    # on the parent's executor (a review).
    worker = Worker("test-fork")
    assert worker.submit(lambda: 1).result() == 1  # the parent's thread is running
    pid = os.fork()
    if pid == 0:  # the child: killed by SIGALRM if it hangs
        signal.alarm(20)
        os._exit(0 if worker.submit(lambda: 2).result() == 2 else 1)
    _, status = os.waitpid(pid, 0)
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0, status
