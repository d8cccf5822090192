"""Numba kernels: SI floats and arrays only, no I/O (see physics/kernels/jit.py for the decorator)."""
