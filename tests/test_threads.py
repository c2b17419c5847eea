"""The second solver thread (isph_verify/threads.py): the same bits with one thread or two,
small work never handed off, the variable validated, workers given the cores shared out."""

import numpy as np
import pytest

from isph_verify import threads
from isph_verify.errors import InputError
from isph_verify.isph.solve import solve
from isph_verify.scene import make_scene
from isph_verify.threads import per_worker as threads_per_worker


@pytest.mark.parametrize(
    "kw",
    [
        {"n": 200},  # the Schur path: embedded DST-I inverse (201 = 3 x 67), split products
        {"n": 200, "arrangement": "jittered", "jitter": 0.2, "seed": 4},  # coupled, DST-II
        {"n": 200, "wall_velocity": "mirror"},  # a closure: the divergence's formed blocks
    ],
)
def test_two_threads_give_the_same_bits(monkeypatch, kw):
    """N = 200: 40,000 fluid rows, at MIN_ROWS, so every pair is split with two threads."""
    scene = make_scene(**kw)
    fields = []
    for count in ("1", "2"):
        monkeypatch.setenv(threads.ENV, count)
        assert threads.parallel(200 * 200) == (count == "2")
        sol = solve(scene)
        fields.append((sol.u, sol.p, sol.info["iterations"]))
    (u1, p1, i1), (u2, p2, i2) = fields
    assert i1 == i2 and i1 > 0
    assert np.array_equal(u1, u2) and np.array_equal(p1, p2)


def test_both_runs_both_in_order_and_small_work_stays_here(monkeypatch):
    import threading

    monkeypatch.setenv(threads.ENV, "2")
    where = []

    def f():
        where.append(("f", threading.current_thread().name))
        return 1

    def g():
        where.append(("g", threading.current_thread().name))
        return 2

    assert threads.both(f, g, threads.MIN_ROWS) == (1, 2)
    assert dict(where)["g"].startswith("isph-verify")  # the pool's thread
    where.clear()
    assert threads.both(f, g, threads.MIN_ROWS - 1) == (1, 2)
    assert {name for _, name in where} == {threading.current_thread().name}
    assert threads.fft_workers(threads.MIN_ROWS - 1) == 1
    assert threads.fft_workers(threads.MIN_ROWS) == 2


@pytest.mark.parametrize("bad", ["0", "-1", "65", "two", ""])
def test_a_bad_thread_count_is_refused(monkeypatch, bad):
    monkeypatch.setenv(threads.ENV, bad)
    with pytest.raises(InputError, match="ISPH_VERIFY_THREADS: expected an integer in 1..64"):
        threads.available()


def test_workers_share_the_cores(monkeypatch):
    monkeypatch.setattr(threads, "usable_cores", lambda: 2)
    assert threads_per_worker(1) == 2
    assert threads_per_worker(2) == 1
    assert threads_per_worker(8) == 1
    monkeypatch.setattr(threads, "usable_cores", lambda: 16)
    assert threads_per_worker(4) == threads.MAX_THREADS
    monkeypatch.delenv(threads.ENV, raising=False)
    assert threads.available() == threads.MAX_THREADS
    monkeypatch.setenv(threads.ENV, "1")
    assert threads.available() == 1


def test_a_forked_child_gets_its_own_pool(monkeypatch):
    """After a fork the parent's pool thread is gone in the child: ``both`` there must not
    wait on it forever (the child exits 0 within the timeout, with the right results)."""
    import multiprocessing as mp

    monkeypatch.setenv(threads.ENV, "2")
    assert threads.both(lambda: 1, lambda: 2, threads.MIN_ROWS) == (1, 2)  # pool started
    ctx = mp.get_context("fork")
    proc = ctx.Process(target=_child_both)
    proc.start()
    proc.join(60)
    alive = proc.is_alive()
    if alive:
        proc.kill()
    assert not alive and proc.exitcode == 0


def _child_both():
    import sys

    ok = threads.both(lambda: 3, lambda: 4, threads.MIN_ROWS) == (3, 4)
    sys.exit(0 if ok else 1)
