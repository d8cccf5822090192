"""The engine: the case, the registries, the run driver and context, the recorder, the outputs and the
run's figures. Imports the physics, never the applications."""
