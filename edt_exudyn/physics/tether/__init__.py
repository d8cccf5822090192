"""Flexible tether on exudyn (issue 6)."""
