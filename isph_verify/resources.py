"""Memory available to this process, and the check every allocating command makes before work.

The available memory is the smallest of: the cgroup's limit minus its usage (cgroup v2
``memory.max - memory.current``, v1 ``memory.limit_in_bytes - memory.usage_in_bytes``, on the
process's own cgroup and every ancestor), the kernel's ``MemAvailable`` (/proc/meminfo), and the
headroom left by ``RLIMIT_AS`` / ``RLIMIT_DATA`` when set. A plan whose estimate does not fit is
refused with one line (InputError, exit status 2) naming the estimate, what is available and
the largest size that fits, before anything is allocated.
"""

from __future__ import annotations

from contextlib import contextmanager

from pathlib import Path

from .errors import InputError

CGROUP_ROOT = Path("/sys/fs/cgroup")
PROC_SELF_CGROUP = Path("/proc/self/cgroup")
MEMINFO = Path("/proc/meminfo")
PROC_SELF_STATUS = Path("/proc/self/status")
# cgroup v1 reports "no limit" as the largest page-aligned int64 (about 9.2e18): any limit
# beyond 2^62 bytes is treated as none
UNLIMITED = 2**62
FRACTION = 0.9  # share of the available memory a plan may use: the rest is the interpreter's
OVERRIDE_FLAG = "--ignore-memory-check"


def _read_int(path: Path) -> int | None:
    try:
        text = path.read_text().strip()
    except (OSError, UnicodeDecodeError):
        return None
    if text == "max":  # cgroup v2: no limit
        return None
    try:
        return int(text)
    except ValueError:
        return None


def _cgroup_dirs(root: Path, proc_cgroup: Path) -> list[tuple[Path, str]]:
    """(folder, version) of this process's memory cgroup and its ancestors, leaf first."""
    try:
        lines = proc_cgroup.read_text().splitlines()
    except OSError:
        lines = []
    out = []
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        _, controllers, rel = parts
        if controllers == "":  # v2 unified hierarchy
            base, version = root, "v2"
            if not (root / "cgroup.controllers").exists() and (root / "unified").is_dir():
                base = root / "unified"  # hybrid mount: v2 beside the v1 controllers
        elif "memory" in controllers.split(","):
            base, version = root / "memory", "v1"
        else:
            continue
        leaf = base / rel.lstrip("/")
        # inside a container the process's cgroup is often mounted at the root itself
        start = leaf if leaf.is_dir() else base
        d = start
        while True:
            out.append((d, version))
            if d == base or base not in d.parents:
                break
            d = d.parent
    return out


def cgroup_available_bytes(root=CGROUP_ROOT, proc_cgroup=PROC_SELF_CGROUP) -> int | None:
    """Smallest (limit - usage) over this process's memory cgroup and its ancestors.

    Parameters
    ----------
    root : path
        Where the cgroup file systems are mounted.
    proc_cgroup : path
        The process's cgroup membership (``/proc/self/cgroup``).

    Returns
    -------
    int or None
        Bytes, or None when no cgroup sets a limit.
    """
    best = None
    for d, version in _cgroup_dirs(Path(root), Path(proc_cgroup)):
        if version == "v2":
            limit, usage = _read_int(d / "memory.max"), _read_int(d / "memory.current")
        else:
            limit = _read_int(d / "memory.limit_in_bytes")
            usage = _read_int(d / "memory.usage_in_bytes")
        if limit is None or limit >= UNLIMITED:
            continue
        free = max(limit - (usage or 0), 0)
        best = free if best is None else min(best, free)
    return best


def meminfo_available_bytes(path=MEMINFO) -> int | None:
    """``MemAvailable`` of /proc/meminfo in bytes (None if not readable)."""
    try:
        for line in Path(path).read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024  # reported in kB
    except (OSError, ValueError, IndexError):
        return None
    return None


def _status_bytes(field: str, path=PROC_SELF_STATUS) -> int:
    try:
        for line in Path(path).read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 0


def rlimit_available_bytes() -> int | None:
    """Headroom under RLIMIT_AS (address space) and RLIMIT_DATA (data segment), if set."""
    try:
        import resource
    except ImportError:  # not POSIX
        return None
    best = None
    for name, used in (("RLIMIT_AS", "VmSize"), ("RLIMIT_DATA", "VmData")):
        lim = getattr(resource, name, None)
        if lim is None:
            continue
        soft, _ = resource.getrlimit(lim)
        if soft == resource.RLIM_INFINITY or soft < 0:
            continue
        free = max(soft - _status_bytes(used), 0)
        best = free if best is None else min(best, free)
    return best


def memory_limits() -> dict:
    """Every limit that applies, in bytes: {"cgroup", "MemAvailable", "rlimit"} (present
    keys only)."""
    out = {
        "cgroup": cgroup_available_bytes(),
        "MemAvailable": meminfo_available_bytes(),
        "rlimit": rlimit_available_bytes(),
    }
    return {k: v for k, v in out.items() if v is not None}


def available_memory_gb() -> float | None:
    """Memory this process may still allocate, in GB (1e9 bytes): the smallest limit.

    Returns
    -------
    float or None
        None when nothing is known (no /proc, no cgroup, no rlimit).
    """
    limits = memory_limits()
    return min(limits.values()) / 1e9 if limits else None


def largest_fitting(estimate, budget_gb: float, low: int, high: int) -> int | None:
    """Largest size in [low, high] whose ``estimate(size)`` (GB, non-decreasing in size)
    is at most ``budget_gb``, by bisection; None if not even ``low`` fits."""
    if estimate(low) > budget_gb:
        return None
    if estimate(high) <= budget_gb:
        return high
    lo, hi = low, high  # estimate(lo) fits, estimate(hi) does not
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if estimate(mid) <= budget_gb:
            lo = mid
        else:
            hi = mid
    return lo


def check_memory(
    estimate_gb: float,
    what: str,
    largest=None,
    override: bool = False,
    sizes: tuple = (3, 4000),
    size_name: str = "n",
    available_gb: float | None = None,
    fraction: float = FRACTION,
    override_flag: str = OVERRIDE_FLAG,
) -> None:
    """Refuse a plan that does not fit in memory, before it allocates anything.

    Parameters
    ----------
    estimate_gb : float
        The plan's memory estimate in GB.
    what : str
        What is refused (the command or parameter), quoted at the start of the message.
    largest : callable, optional
        ``size -> estimate_gb``: with it the message names the largest ``size_name`` in
        ``sizes`` (inclusive range) that fits.
    override : bool
        True: never refuse (the user knows better: swap, an estimate that is too high).
    available_gb : float, optional
        The memory available; default ``available_memory_gb()``.
    fraction : float
        Share of the available memory a plan may take (the rest: interpreter, libraries).
    override_flag : str
        The command-line flag named in the message.

    Raises
    ------
    InputError
        One line: the estimate, the memory available, the largest size that fits.
    """
    if override:
        return
    avail = available_memory_gb() if available_gb is None else available_gb
    if avail is None:
        return  # nothing known to compare with
    budget = fraction * avail
    if estimate_gb <= budget:
        return
    hint = ""
    if largest is not None:
        n = largest_fitting(largest, budget, *sizes)
        hint = (
            f"; largest {size_name} that fits: {n}"
            if n is not None
            else f"; no {size_name} in [{sizes[0]}, {sizes[1]}] fits"
        )
    raise InputError(
        f"{what}: needs an estimated {estimate_gb:.3g} GB, {avail:.3g} GB "
        f"available ({fraction:.0%} usable){hint}; {override_flag} to run anyway"
    )


def limits_text() -> str:
    """The limits as one line of text (for `isph-verify plan`)."""
    lim = memory_limits()
    return ", ".join(f"{k} {v / 1e9:.3g} GB" for k, v in lim.items()) or "no limit known"


__all__ = [
    "OVERRIDE_FLAG",
    "available_memory_gb",
    "cgroup_available_bytes",
    "check_memory",
    "largest_fitting",
    "limits_text",
    "meminfo_available_bytes",
    "memory_limits",
    "rlimit_available_bytes",
]


def one_blas_thread():
    """A context with one BLAS thread (``threadpoolctl``) for the Krylov and Arnoldi loops.

    Their dots, norms and level-2 updates are memory bound, so threads do not speed them up,
    and on a shared machine a busy core stalls every spinning BLAS thread. Measured on a
    loaded 2-core machine, one thread against two: steady GMRES at N = 100, h = 1.2 dx 0.35 s
    against 0.9-12 s; ARPACK in the N = 100 stability check 0.5 s against 31 s; the FEM's
    recovered-gradient CG 0.07 s against 1.0 s; the AMG null-vector solve at 400 x 400
    jittered 2.4 s against 4.8 s of CPU. A threaded dot product also adds its partial sums in
    another order, so iterates would differ in their last bits from a one-thread run.
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


AMG_SEED = 20241215  # the legacy global RNG's seed around pyamg's set-up (``seeded_legacy_rng``)


@contextmanager
def seeded_legacy_rng(seed: int = AMG_SEED):
    """numpy's legacy global RNG seeded for the duration, and restored afterwards.

    pyamg's smoothed aggregation estimates spectral radii (the prolongation smoother's
    weight) by Arnoldi from ``np.random.rand`` start vectors, so an unseeded process gets a
    slightly different hierarchy each run: two solves of the 400 x 400 jittered null vector
    differed by 5e-9 - 3e-8 and the steady fields by 1e-13. Seeding it makes the set-up, and
    every result after it, the same bits in every run and executor (the brief's "same
    inputs, same bits"); the caller's own use of the global RNG is not disturbed."""
    import numpy as np

    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)
