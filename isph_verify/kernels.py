"""Smoothing kernels in two dimensions.

Each kernel is written in the dimensionless distance q = r/h as ``w(q)`` and ``dw(q) = dw/dq``,
with the 2-D normalisation built in, so that

    W(r, h) = w(r/h) / h**2,        dW/dr(r, h) = dw(r/h) / h**3,

and the support is ``r < support * h``. All functions are vectorised over arrays of distances.

The cubic spline is the one used by Shao & Lo (2003) and by the paper (M4 spline of Monaghan &
Lattanzio 1985, 2-D normalisation 10/(7 pi h^2), support 2h).
"""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Callable

import numpy as np

from .registry import Registry

Array = np.ndarray


@dataclass(frozen=True)
class Kernel:
    name: str
    support: float  # support radius in units of h
    w: Callable[[Array], Array]  # dimensionless W(q) * h^2
    dw: Callable[[Array], Array]  # dimensionless dW/dq * h^2

    def W(self, r, h: float) -> Array:
        """Kernel value W(r, h) (2-D, integrates to 1 over the plane)."""
        return self.w(np.asarray(r, dtype=float) / h) / h**2

    def dWdr(self, r, h: float) -> Array:
        """Radial derivative dW/dr (<= 0)."""
        return self.dw(np.asarray(r, dtype=float) / h) / h**3

    def radius(self, h: float) -> float:
        """Support radius in length units."""
        return self.support * h


def _piecewise(q, inner, outer):
    """s-free value of a kernel with one branch on q < 1 and one on 1 <= q < 2 (0 beyond,
    and for NaN), each branch evaluated only on its own distances: ``np.where`` would evaluate
    both everywhere (measured 2.5x slower on the 9 x 10^6 pairs of N = 1000). Every element
    gets the same expression as in the ``np.where`` form, so the same bits."""
    q = np.asarray(q, dtype=float)
    out = np.zeros(q.shape)
    near = q < 1.0
    out[near] = inner(q[near])
    mid = q < 2.0
    mid &= ~near
    out[mid] = outer(q[mid])
    return out


def _cubic_w_inner(q):  # 1 - 1.5 q^2 + 0.75 q^3, in place on the (copied) branch
    t = q**2
    t *= 1.5
    np.subtract(1.0, t, out=t)
    q **= 3
    q *= 0.75
    t += q
    return t


def _cubic_w_outer(q):  # 0.25 (2 - q)^3
    np.subtract(2.0, q, out=q)
    q **= 3
    q *= 0.25
    return q


def _cubic_dw_inner(q):  # -3 q + 2.25 q^2
    t = q * -3.0
    q **= 2
    q *= 2.25
    t += q
    return t


def _cubic_dw_outer(q):  # -0.75 (2 - q)^2
    np.subtract(2.0, q, out=q)
    q **= 2
    q *= -0.75
    return q


_CUBIC_NORM = 10.0 / (7.0 * np.pi)


def _cubic_w(q):
    out = _piecewise(q, _cubic_w_inner, _cubic_w_outer)
    out *= _CUBIC_NORM
    return out[()]


def _cubic_dw(q):
    out = _piecewise(q, _cubic_dw_inner, _cubic_dw_outer)
    out *= _CUBIC_NORM
    return out[()]


def _pos(x, p):
    """max(x, 0)**p, the truncated powers that the B-spline kernels are sums of."""
    return np.where(x > 0.0, x, 0.0) ** p


def _quintic_w(q):
    # Morris et al. (1997), support 3h, 2-D normalisation 7/(478 pi h^2)
    q = np.asarray(q)
    s = 7.0 / (478.0 * np.pi)
    return s * (_pos(3.0 - q, 5) - 6.0 * _pos(2.0 - q, 5) + 15.0 * _pos(1.0 - q, 5))


def _quintic_dw(q):
    q = np.asarray(q)
    s = 7.0 / (478.0 * np.pi)
    return -5.0 * s * (_pos(3.0 - q, 4) - 6.0 * _pos(2.0 - q, 4) + 15.0 * _pos(1.0 - q, 4))


def _wendland_w(q):
    # Wendland C2 (Dehnen & Aly 2012 form with support 2h), 2-D normalisation 7/(4 pi h^2)
    q = np.asarray(q)
    s = 7.0 / (4.0 * np.pi)
    return s * _pos(1.0 - 0.5 * q, 4) * (2.0 * q + 1.0)


def _wendland_dw(q):
    q = np.asarray(q)
    s = 7.0 / (4.0 * np.pi)
    return s * (-5.0) * q * _pos(1.0 - 0.5 * q, 3)


# the kernel registry: adding a kernel is one (w, dw) pair and one line here
KERNELS: Registry[Kernel] = Registry("kernel")
KERNELS.register("cubic", Kernel("cubic", 2.0, _cubic_w, _cubic_dw))
KERNELS.register("quintic", Kernel("quintic", 3.0, _quintic_w, _quintic_dw))
KERNELS.register("wendland2", Kernel("wendland2", 2.0, _wendland_w, _wendland_dw))


def get_kernel(name) -> Kernel:
    """Look a kernel up by name (a ``Kernel`` passes through); unknown names are an
    InputError listing the valid ones."""
    if isinstance(name, Kernel):
        return name
    return KERNELS.get(name)
