"""The shipped system definitions (TOML) that cases pull in by name, installed as edt_exudyn.models."""
