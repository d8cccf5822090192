"""The shipped benchmark cases (TOML), installed as edt_exudyn.cases."""
