"""Numba kernels: SI floats and arrays only, no I/O (see kernels/jit.py for the decorator)."""
