"""The 1-D root-finding steps the OML solvers share (docs/electrical.md, "Kernel modules").

Each solver keeps its own residual, bracket and convergence test (they differ: a table
lookup, a closed form, a tolerance in log or linear variables); these are the steps they
have in common, so that the arithmetic is written once:

- the Illinois variant of regula falsi (Dowell & Jarratt 1971): the secant point of the
  bracket, and the bracket update that halves the stale end's value when the same end is
  kept twice (superlinear, and never slower than bisection by much);
- Newton's step safeguarded by bisection for a monotonically increasing function.

The bracket-and-Brent shooting of oml_shooting (``_bracket``, ``_brent``) calls its residual
through the emitter entry and stays there.
"""
from edt_exudyn.physics.kernels.jit import njit


@njit
def illinois_point(a, fa, b, fb):
    """The secant point of the bracket [a, b] with values fa, fb (the midpoint if fa == fb)."""
    if fb == fa:
        return 0.5 * (a + b)
    return (a * fb - b * fa) / (fb - fa)


@njit
def illinois_update(a, fa, b, fb, x, f, side):
    """The bracket after a new point x with value f (Illinois). ``side`` is the end kept last
    (1: x replaced b, -1: x replaced a, 0: none yet). Returns (a, fa, b, fb, side)."""
    if (f > 0.0) == (fb > 0.0):
        b, fb = x, f
        if side == 1:
            fa *= 0.5
        side = 1
    else:
        a, fa = x, f
        if side == -1:
            fb *= 0.5
        side = -1
    return a, fa, b, fb, side


@njit
def newton_bisect_step(x, f, df, lo, hi):
    """One Newton step on an increasing function with value f = F(x) - target and slope df,
    kept inside the bracket [lo, hi], which the sign of f narrows first (bisection where
    Newton leaves it). Returns (x_new, lo, hi, converged): converged when the step is below
    1e-15 (1 + x)."""
    if f > 0.0:
        hi = x
    else:
        lo = x
    xn = x - f / df
    if not (lo < xn < hi):
        xn = 0.5 * (lo + hi)
    return xn, lo, hi, abs(xn - x) <= 1e-15 * (1.0 + x)
