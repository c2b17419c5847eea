"""The ``solver = "auto"`` rule of the steady solve: sparse LU or GMRES, by size and set.

One place for ``steady.solve_steady`` (which takes the path) and ``plan.steady_path`` (which
predicts it for the cost estimates). Periodic sets other than the channel take LU whatever
the rule says (``steady.solve_steady``: no transform inverse for them).

Measured (``solve_steady`` alone, build excluded, each solve on a fresh discretisation,
fastest of 5, one BLAS thread for GMRES; 2-core machine shared with other work, so a few ms
are noise), ms direct / krylov, cubic kernel and Method 1 unless said:

=====================  ======  ======  ======  ======  ======  ======  ======
lattice                N = 14  16      17      18      20      22      25
=====================  ======  ======  ======  ======  ======  ======  ======
h = dx                 7/9     11/17   10/9    12/16   20/15   18/20   25/11
h = dx, Method 2       8/12    11/19   10/12   15/19   21/19   19/23   26/13
h = dx, Method 3       8/9     12/16   10/11   14/16   13/13   24/14   24/12
h = dx, Method 4       7/12    12/20   10/12   11/16   22/21   27/17   26/15
h = dx, Wendland C2    8/10    12/16   11/10   12/16   24/29   20/14   26/13
h = dx, quintic        23/15   20/15   27/13   36/21   62/19   73/19   62/21
h = 1.2 dx             16/11   17/11   20/12   37/18   46/18   65/21   82/22
h = 1.5 dx, Method 2   21/20   27/16   40/18   51/26   76/25   73/28   110/27
h = 2.0 dx, Method 2   62/25   63/19   72/17   138/32  120/21  173/24  259/29
=====================  ======  ======  ======  ======  ======  ======  ======

At h = dx the crossover is at N = 20-22 (LU faster by a few ms below); wider supports favour
GMRES at every N measured, but by 5-80 ms a solve, which the rule leaves (it sees N only):
LU up to ``LU_MAX_SIDE`` = 19. Fields agree within 3.1e-11 relative (u, p) in this table and
within 2.6e-10 at the atlas points below (the hydrostatic scene's velocity, a rounding-level
current of 1e-4, within 6e-13 absolute; the channel's pressure is rounding on both paths,
3e-12 by LU, 3e-15 by GMRES). Every extreme point of the atlas (h/dx 0.8-2.5 for the three
kernels and Methods 1-3, eta/h up to 1, Method 2's d from 0.1 to 3, both velocity closures
and both operator sets with Methods 1 and 4, the channel and the hydrostatic scene, lid
speeds 1e-6 and 1e6 at Re 1e-9 and 1) converged on GMRES at N = 21, 30 and 40 (the
channel in 1 iteration, the others in at most 39), in less time than LU in every case.

Off the lattice (jittered, relaxed) the coupled GMRES is slower than LU for strong
disorder at every N up to 40: jitter 0.5, h = dx, Method 2 took 246, 316, 218, 1630 and
1794 iterations at N = 21, 25, 30, 35, 40 (134 / 34, 226 / 43, 113 / 67, 981 / 129,
1114 / 132 ms krylov / direct; fields up to 4e-8 from LU's), Method 1 82-190 iterations;
at jitter 0.2-0.3 with Method 2 it is slower up to N = 25. So the rule off the lattice
stays LU up to ``LU_MAX_SIDE_OFF_LATTICE`` = 40, as before (moderate disorder would gain:
jitter 0.2, h = 1.2 dx, N = 40, 54 ms krylov, 274 ms direct; not taken, since the iteration
count depends on the disorder and the method, which the rule does not see).
"""

from __future__ import annotations

LU_MAX_SIDE = 19  # lattice sets: sparse LU up to this many fluid particles per side
LU_MAX_SIDE_OFF_LATTICE = 40  # jittered or relaxed sets


def auto_solver(n_side: int, on_lattice: bool) -> str:
    """``"direct"`` or ``"krylov"``: the family ``solver = "auto"`` takes for a set of
    ``n_side`` fluid particles per side, on the lattice or off it."""
    limit = LU_MAX_SIDE if on_lattice else LU_MAX_SIDE_OFF_LATTICE
    return "direct" if n_side <= limit else "krylov"
