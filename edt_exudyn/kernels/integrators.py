"""Compiled integration loops: adaptive DOP853 (Hairer, Norsett & Wanner) and fixed-step RK4.

Both share one contract, the compiled form of an init/step pair: they advance the state
from ``t`` towards ``t_end``, write the state at every output time they pass, stop early
when the geodetic altitude falls below ``stop_alt_m`` (the crossing located on the dense
output), and return ``(status, t, y, h, i_out, nfev)`` so that the Python driver can call
them chunk by chunk (progress bar, signals, checkpoints) without losing the step size.
A chunk ends after ``max_steps`` accepted steps (``STATUS_PAUSED``), never at a time the
driver picks: the step sequence, and so the result, does not depend on how the run was cut
into chunks, which is what makes a resumed run equal an uninterrupted one.

A run never goes on with garbage: a non-finite derivative at an accepted state
(``STATUS_NOT_FINITE_FORCE``), a non-finite state (``STATUS_NOT_FINITE``), or a step that
no longer moves time (below ``MIN_STEP_S`` or ``t + h == t``: ``STATUS_STEP_TOO_SMALL``) ends it.

DOP853 follows scipy.integrate's implementation: the same tableau (passed in, from
scipy's coefficient module), the same mixed 3rd/5th-order error norm and step control,
and the 7th-order dense output, computed only for steps that contain an output time.
"""
import math

import numpy as np

from .rhs import derivative, stop_event
from .frames import geodetic_from_ecef
from .jit import njit
from .layout import BLK_FORCE, FORCE_WGS84_A, FORCE_WGS84_F
from .status import (STATUS_ALTITUDE, STATUS_DONE, STATUS_NOT_FINITE, STATUS_NOT_FINITE_FORCE,  # noqa: F401
                     STATUS_STEP_TOO_SMALL)

STATUS_PAUSED = 100      # not a run's end: max_steps taken before t_end, call again
MIN_STEP_S = 1e-6        # DOP853: an adaptive step below this has collapsed

SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0


@njit
def _altitude(y, blocks):
    # geodetic height does not depend on the Earth's rotation angle (a rotation about z)
    # the attitude model's stop event reads as an altitude of -inf (status.py tells them apart)
    if stop_event(y, blocks):
        return -math.inf
    f = blocks[BLK_FORCE]
    return geodetic_from_ecef(y[0], y[1], y[2], f[FORCE_WGS84_A], f[FORCE_WGS84_F])[2]


@njit
def _dense_coefficients(t_old, h, y_old, y_new, K, A, C, D, blocks, F):
    # the three extra stages of the 7th-order interpolant (scipy's Dop853DenseOutput)
    n = y_old.size
    ytmp = np.empty(n)
    for s in range(13, 16):
        for j in range(n):
            acc = 0.0
            for k in range(s):
                acc += A[s, k] * K[k, j]
            ytmp[j] = y_old[j] + h * acc
        derivative(t_old + C[s] * h, ytmp, blocks, K[s])
    for j in range(n):
        dy = y_new[j] - y_old[j]
        F[0, j] = dy
        F[1, j] = h * K[0, j] - dy
        F[2, j] = 2.0 * dy - h * (K[12, j] + K[0, j])
        for r in range(4):
            acc = 0.0
            for k in range(16):
                acc += D[r, k] * K[k, j]
            F[3 + r, j] = h * acc


@njit
def _dense_eval(x, y_old, F, out):
    n = y_old.size
    for j in range(n):
        v = 0.0
        for i in range(7):
            v += F[6 - i, j]
            if i % 2 == 0:
                v *= x
            else:
                v *= 1.0 - x
        out[j] = v + y_old[j]


@njit
def dop853(t, y0, h, t_end, rtol, atol, out_t, out_y, i_out, stop_alt_m, max_steps, blocks, A, B, C, E3, E5, D):
    """Advance with DOP853 from ``t`` to ``t_end``; see the module docstring for the contract."""
    n = y0.size
    y = y0.copy()
    y_new = np.empty(n)
    ytmp = np.empty(n)
    K = np.empty((16, n))
    F = np.empty((7, n))
    nfev = 0
    derivative(t, y, blocks, K[0])
    nfev += 1
    for j in range(n):
        if not math.isfinite(K[0, j]):
            return STATUS_NOT_FINITE_FORCE, t, y, h, i_out, nfev
    if h <= 0.0:
        h = 10.0
    steps = 0
    while t < t_end:
        if steps >= max_steps:
            return STATUS_PAUSED, t, y, h, i_out, nfev
        steps += 1
        h = min(h, t_end - t)
        accepted = False
        rejected_not_finite = False
        while not accepted:
            if h < MIN_STEP_S or t + h == t:
                if rejected_not_finite:
                    return STATUS_NOT_FINITE_FORCE, t, y, h, i_out, nfev
                return STATUS_STEP_TOO_SMALL, t, y, h, i_out, nfev
            for s in range(1, 12):
                for j in range(n):
                    acc = 0.0
                    for k in range(s):
                        acc += A[s, k] * K[k, j]
                    ytmp[j] = y[j] + h * acc
                derivative(t + C[s] * h, ytmp, blocks, K[s])
            for j in range(n):
                acc = 0.0
                for k in range(12):
                    acc += B[k] * K[k, j]
                y_new[j] = y[j] + h * acc
            derivative(t + h, y_new, blocks, K[12])
            nfev += 12
            err5 = 0.0
            err3 = 0.0
            for j in range(n):
                sc = atol + rtol * max(abs(y[j]), abs(y_new[j]))
                e5 = 0.0
                e3 = 0.0
                for k in range(13):
                    e5 += E5[k] * K[k, j]
                    e3 += E3[k] * K[k, j]
                err5 += (e5 / sc) ** 2
                err3 += (e3 / sc) ** 2
            if err5 == 0.0 and err3 == 0.0:
                err = 0.0
            else:
                err = h * err5 / math.sqrt((err5 + 0.01 * err3) * n)
            if not math.isfinite(err):
                rejected_not_finite = True
                h *= MIN_FACTOR
                continue
            rejected_not_finite = False
            if err < 1.0:
                accepted = True
                if err == 0.0:
                    factor = MAX_FACTOR
                else:
                    factor = min(MAX_FACTOR, SAFETY * err ** (-1.0 / 8.0))
                h_used = h
                h = h * factor
            else:
                h *= max(MIN_FACTOR, SAFETY * err ** (-1.0 / 8.0))
        t_old = t
        t = t_old + h_used
        have_dense = False
        alt = _altitude(y_new, blocks)
        if alt < stop_alt_m:
            _dense_coefficients(t_old, h_used, y, y_new, K, A, C, D, blocks, F)
            nfev += 3
            have_dense = True
            # bisection for the crossing on the interpolant
            lo = 0.0
            hi = 1.0
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                _dense_eval(mid, y, F, ytmp)
                if _altitude(ytmp, blocks) < stop_alt_m:
                    hi = mid
                else:
                    lo = mid
            t_cross = t_old + hi * h_used
            while i_out < out_t.size and out_t[i_out] < t_cross:
                _dense_eval((out_t[i_out] - t_old) / h_used, y, F, out_y[i_out])
                i_out += 1
            _dense_eval(hi, y, F, ytmp)
            return STATUS_ALTITUDE, t_cross, ytmp.copy(), h, i_out, nfev
        while i_out < out_t.size and out_t[i_out] <= t:
            if not have_dense:
                _dense_coefficients(t_old, h_used, y, y_new, K, A, C, D, blocks, F)
                nfev += 3
                have_dense = True
            _dense_eval((out_t[i_out] - t_old) / h_used, y, F, out_y[i_out])
            i_out += 1
        for j in range(n):
            y[j] = y_new[j]
            K[0, j] = K[12, j]
            if not math.isfinite(y[j]):
                return STATUS_NOT_FINITE, t, y, h, i_out, nfev
    return STATUS_DONE, t, y, h, i_out, nfev


@njit
def rk4(t, y0, h_fixed, t_end, out_t, out_y, i_out, stop_alt_m, max_steps, blocks):
    """Classic fixed-step RK4; steps are shortened to land on output times exactly."""
    n = y0.size
    y = y0.copy()
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    ytmp = np.empty(n)
    y_new = np.empty(n)
    nfev = 0
    eps = 1e-9 * max(1.0, abs(t_end))
    steps = 0
    while t < t_end - eps:
        if steps >= max_steps:
            return STATUS_PAUSED, t, y, h_fixed, i_out, nfev
        steps += 1
        h = min(h_fixed, t_end - t)
        if i_out < out_t.size and out_t[i_out] - t < h + eps:
            h = max(out_t[i_out] - t, eps)
        if t + h == t:
            return STATUS_STEP_TOO_SMALL, t, y, h_fixed, i_out, nfev
        derivative(t, y, blocks, k1)
        for j in range(n):
            ytmp[j] = y[j] + 0.5 * h * k1[j]
        derivative(t + 0.5 * h, ytmp, blocks, k2)
        for j in range(n):
            ytmp[j] = y[j] + 0.5 * h * k2[j]
        derivative(t + 0.5 * h, ytmp, blocks, k3)
        for j in range(n):
            ytmp[j] = y[j] + h * k3[j]
        derivative(t + h, ytmp, blocks, k4)
        nfev += 4
        for j in range(n):
            if not math.isfinite(k1[j]):
                return STATUS_NOT_FINITE_FORCE, t, y, h_fixed, i_out, nfev
        for j in range(n):
            y_new[j] = y[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            if not math.isfinite(y_new[j]):
                return STATUS_NOT_FINITE, t, y, h_fixed, i_out, nfev
        t += h
        for j in range(n):
            y[j] = y_new[j]
        while i_out < out_t.size and out_t[i_out] <= t + eps:
            for j in range(n):
                out_y[i_out, j] = y[j]
            i_out += 1
        if _altitude(y, blocks) < stop_alt_m:
            # a fixed-step method reports the first step end below the threshold
            return STATUS_ALTITUDE, t, y, h_fixed, i_out, nfev
    return STATUS_DONE, t, y, h_fixed, i_out, nfev
