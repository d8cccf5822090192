"""Issue 27 item 1: a --set that names a model file applies it (it was recorded in
summary.json and never merged: the summary described hardware that never ran)."""
import tomllib
from importlib import resources

import pytest

from edt_exudyn.engine.case import SCHEMA, load_case
from edt_exudyn.errors import CaseError


def _model(name):
    """Reference: the model file read here, independently of the case loader."""
    with resources.files("edt_exudyn.models").joinpath(f"{name}.toml").open("rb") as fh:
        return tomllib.load(fh)


@pytest.mark.parametrize("section, name", [("tether", "tether_round_2km"), ("electric", "hardware_em4"),
                                           ("tether", "tether_tape_2km")])
def test_a_model_named_by_set_is_merged(section, name):
    case = load_case("EM1-tape", [f"{section}.model={name}"])
    assert case[f"{section}.model"] == name
    for sec, values in _model(name).items():
        for key, value in values.items():
            assert case[f"{sec}.{key}"] == value, f"{sec}.{key}"


def test_the_new_model_replaces_the_old_one_rather_than_stacking_on_it():
    tape = _model("tether_tape_2km")["tether"]
    case = load_case("EM1-tape", ["tether.model=tether_round_2km"])
    for key in set(tape) - set(_model("tether_round_2km")["tether"]):
        assert case[f"tether.{key}"] == SCHEMA["tether"][key].default, key


def test_other_overrides_still_apply_after_the_model():
    case = load_case("EM1-tape", ["tether.model=tether_round_2km", "tether.length_m=3000"])
    assert case["tether.length_m"] == 3000.0 and case["tether.cross_section"] == "round"


def test_an_unknown_model_in_set_is_refused_naming_set():
    with pytest.raises(CaseError, match=r"^--set: tether\.model: model file 'no_such_tether' does not exist"):
        load_case("EM1-tape", ["tether.model=no_such_tether"])


def test_the_run_uses_the_hardware_it_records():
    from edt_exudyn.engine.simulation import run_case
    short = {"simulation.duration_days": 600.0 / 86400.0}
    round_run = run_case("EM1-tape", dict(short, **{"tether.model": "tether_round_2km"}))
    assert round_run.summary["inputs"]["tether"]["cross_section"] == "round"
    tape_run = run_case("EM1-tape", short)
    # a round tether of 2 mm radius collects on its perimeter 2 pi r, not the tape's 2 (w + t)
    assert round_run.columns["Lstar_m"][0] != tape_run.columns["Lstar_m"][0]
