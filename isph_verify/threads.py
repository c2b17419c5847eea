"""A second thread for the independent halves of one large solve.

The steady GMRES at N >= 200 spends its time in sparse products and transforms that come in
independent pairs: V_FF on u and on v, the two halves of the divergence and of the gradient,
the 2-D transforms of two components. scipy's ``csr_matvec`` and pocketfft release the GIL, so
on a 2-core machine the pair runs in the time of one and a bit (measured at 400 x 400: the two
viscous products 3.7 -> 2.1 ms, a 402 x 402 DCT pair 4.4 -> 3.5 ms). Each product is still
computed by one thread in its own order, and pocketfft splits a multi-dimensional transform
into whole 1-D transforms, so the results are the same bits with one thread or two (tested).

Below ``MIN_ROWS`` rows the hand-off to the second thread (tens of microseconds) costs more
than it saves, so small solves never use it. A study runs its cases on worker processes with
the cores shared out (``per_worker``: two workers on two cores get one thread each, as they
get one BLAS thread). ``ENV`` (``ISPH_VERIFY_THREADS``) sets the number for
this process; unset, it is min(2, the cores this process may run on).
"""

from __future__ import annotations

import os

from .errors import InputError

ENV = "ISPH_VERIFY_THREADS"
MAX_THREADS = 2  # the work comes in pairs
MIN_ROWS = 40_000  # rows of a product (or grid points of a transform) worth a hand-off

_pool = None


def _forget_pool() -> None:
    """In a forked child: the parent's pool thread does not exist there, so start afresh."""
    global _pool
    _pool = None


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool)


def available() -> int:
    """Threads one solve may use: ``ENV`` if set (1..64), else min(2, usable cores)."""
    text = os.environ.get(ENV)
    if text is not None:
        try:
            value = int(text)
        except ValueError:
            value = 0
        if not 1 <= value <= 64:
            raise InputError(f"{ENV}: expected an integer in 1..64, got {text!r}")
        return min(value, MAX_THREADS)
    return per_worker(1)


def per_worker(workers: int) -> int:
    """Threads for each of ``workers`` processes on this machine: the usable cores shared
    out, at least one, at most ``MAX_THREADS`` (two workers on two cores: one each)."""
    return max(1, min(MAX_THREADS, usable_cores() // max(1, workers)))


def usable_cores() -> int:
    """The cores this process may run on (its affinity mask; the CPU count elsewhere)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def parallel(size: int) -> bool:
    """True when work of ``size`` rows is split over two threads."""
    return size >= MIN_ROWS and available() >= 2


def both(f, g, size: int):
    """``(f(), g())``, with ``g`` on the second thread when ``parallel(size)``.

    Called from the solving thread only (a task that called ``both`` itself would wait for
    the one pool thread it occupies)."""
    if not parallel(size):
        return f(), g()
    global _pool
    if _pool is None:
        from concurrent.futures import ThreadPoolExecutor  # lazy: the small paths never need it

        _pool = ThreadPoolExecutor(1, thread_name_prefix="isph-verify")
    later = _pool.submit(g)
    first = f()
    return first, later.result()


def fft_workers(size: int) -> int:
    """``workers`` for a scipy.fft transform of ``size`` grid points."""
    return available() if parallel(size) else 1
