"""The applications: the CLI, sweeps, campaign, report, bench, cross-checks. Import the engine and the physics."""
