"""Tiny producers for tests/test_studies.py, importable by worker processes (spawn, Dask)."""

import os
import time
from pathlib import Path

import numpy as np

from isph_verify.studies.cases import Output, register_producer

FACTOR = 1.0  # a test changes it to simulate a code change nobody versioned


def square(params):
    x = params["x"]
    return Output(
        {"x": x, "y": FACTOR * x * x, "label": f"x={x}"},
        {"a": FACTOR * np.arange(3.0) * x, "i": np.arange(x)},
    )


def square_estimate(params):
    return {"time_s": float(params["x"]), "memory_gb": float(params.get("mem", 0.0))}


def boom(params):
    if params.get("fail"):
        raise RuntimeError(f"boom at x={params['x']}\nsecond line")
    return {"x": params["x"]}


def nonfinite(params):
    return {"x": float("nan")}


def marker(params):
    """Writes a marker file (to show whether it ran) and returns a record."""
    Path(params["marker"]).write_text("ran")
    return {"ok": True}


def slow(params):
    """Writes its worker's pid once (a test kills that worker), sleeps, then answers."""
    pidfile = Path(params["pidfile"])
    if not pidfile.exists():
        pidfile.write_text(str(os.getpid()))
    time.sleep(params["sleep"])
    return Output({"x": params["x"], "y": params["x"] ** 0.5}, {"z": np.full(4, params["x"])})


def die_once(params):
    """Kills its own worker process the first time (marker file), answers the second time."""
    flag = Path(params["flag"])
    if not flag.exists():
        flag.write_text("died")
        os._exit(1)
    return {"x": params["x"]}


def blas_threads(params):
    """The BLAS thread counts the case runs with (threadpoolctl)."""
    from threadpoolctl import threadpool_info

    counts = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
    return {"blas_threads": counts, "x": params["x"]}


register_producer("t_square", square, estimate=square_estimate)
register_producer("t_blas_threads", blas_threads, volatile=True)
register_producer("t_boom", boom)
register_producer("t_nonfinite", nonfinite)
register_producer("t_marker", marker, estimate=lambda p: {"time_s": 1.0, "memory_gb": p["mem"]})
register_producer("t_slow", slow)
register_producer("t_die_once", die_once)
