"""The physics models: environment, electrics, orbit, gravity, attitude models, the numba kernels and the
exudyn tether. Imports nothing from the engine or the applications."""
