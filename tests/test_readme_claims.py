"""The README's reliability promises (issue 27 item 9), claim by claim: each sentence of the
README's paragraph on bad input and Ctrl-C, and each bullet of the user guide's run section it
points to ("Every option, output column and exit code is in docs/user-guide.md"), is named
here with the test that backs it. The test checks that the sentence is still in the text (a
changed promise needs its test looked at again) and that its backing test exists; the claims
no other test checks directly are checked here (cheap, in-process)."""
import importlib
from pathlib import Path

import pytest

from edt_exudyn.apps import cli

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
GUIDE = (ROOT / "docs" / "user-guide.md").read_text()

# (document, the claim's words as written there, [module::test backing it])
CLAIMS = [
    (README, "Bad input prints one line naming the file, the key and the\nreason, and exits with code 2.",
     ["test_reliability::test_bad_inputs_exit_2_in_one_line", "test_readme_claims::test_bad_input_is_one_line_exit_2"]),
    (README, "Ctrl-C keeps the rows computed so far (exit code 130).",
     ["test_case::test_ctrl_c_writes_what_was_computed"]),
    (GUIDE, "stops at once on Ctrl-C (exit 130)", ["test_first_run::test_ctrl_c_during_the_first_compile_exits_130_at_once"]),
    (GUIDE, "so a killed run leaves a valid file of the rows so far",
     ["test_resume::test_sigkill_then_resume_equals_uninterrupted_run"]),
    (GUIDE, "`--resume` continues from it and writes the same files as an uninterrupted run",
     ["test_resume::test_sigkill_then_resume_equals_uninterrupted_run",
      "test_resume::test_flexible_killed_then_resume_equals_uninterrupted_run"]),
    (GUIDE, "`wall_time_s`, `integration_wall_time_s`, `resumed` and `function_evaluations`",
     ["test_resume::test_sigkill_then_resume_equals_uninterrupted_run"]),
    (GUIDE, "Ctrl-C or SIGTERM stops the run within about a second wherever it is",
     ["test_reliability::test_signal_keeps_rows_and_acts_within_a_second",
      "test_reliability::test_a_signal_during_the_cold_table_build_ends_the_program_within_a_second"]),
    (GUIDE, "(a second signal during the write changes nothing)",
     ["test_reliability::test_repeated_sigint_during_the_write_loses_nothing"]),
    (GUIDE, "A directory holding a run is not overwritten without `--force`",
     ["test_reliability::test_rerun_refused_forced_and_stale_files_cleared"]),
    (GUIDE, "the output path is checked\n  before anything runs", ["test_reliability::test_output_path_checked_before_the_run"]),
    (GUIDE, "an impact at the surface", ["test_reliability::test_surface_impact_at_keplers_time"]),
    (GUIDE, "the environment tables' floor (90 km", ["test_reliability::test_floor_impact_with_drag_150km"]),
    (GUIDE, "a non-finite\n  force or state", ["test_reliability::test_non_finite_force_stops_with_reason"]),
    (GUIDE, "a collapsed step", ["test_reliability::test_step_collapse_stops_instead_of_hanging"]),
    (GUIDE, "a flexible tether beyond 5 % strain or stretch",
     ["test_reliability::test_flexible_run_out_of_physical_bounds_is_not_success"]),
    (GUIDE, "each prints one\n  line naming the file, the key and the reason, and exits with code 2",
     ["test_reliability::test_bad_inputs_exit_2_in_one_line", "test_readme_claims::test_bad_input_is_one_line_exit_2"]),
    (GUIDE, "the Python API raises\n  the same `CaseError`", ["test_case::test_every_bad_override_through_the_api_is_a_case_error"]),
    (GUIDE, "A damaged `sweep.csv` or `sweep.json`",
     ["test_readback::test_a_damaged_sweep_file_is_refused_by_plot_read_sweep_and_the_restart"]),
]


@pytest.mark.parametrize("doc, words, backing", CLAIMS, ids=[c[1][:40] for c in CLAIMS])
def test_each_promise_is_in_the_text_and_has_its_test(doc, words, backing):
    assert words in doc, f"the promise {words!r} is no longer in the text: review its tests {backing}"
    for node in backing:
        module, name = node.split("::")
        assert callable(getattr(importlib.import_module(module), name, None)), f"{node} backs {words!r} but is gone"


@pytest.mark.parametrize("argv, key", [
    (["run", "OPE1", "--set", "orbit.inclination_deg=500"], "orbit.inclination_deg"),
    (["run", "OPE1", "--set", "orbit.nosuchkey=1"], "orbit.nosuchkey"),
    (["run", "OPE1", "--set", "tether.model=nosuchmodel"], "tether.model"),
    (["run", "nosuchcase"], "nosuchcase"),
])
def test_bad_input_is_one_line_exit_2(argv, key, tmp_path, capsys):
    """The README's sentence itself: one line, the file (or the option), the key and a reason."""
    assert cli.main([*argv, "-o", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and key in err and "Traceback" not in err, err
    assert err.count(":") >= 2            # where: key: reason
    assert not any(tmp_path.iterdir())     # nothing ran, nothing written
