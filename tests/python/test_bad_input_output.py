"""Bad-input cases of the results-folder writer, the demo, the command line and the figure helpers (issue #10)."""
import pytest

from myoscale import InputError, demo, output
from myoscale.output import OutputLocationError, ResultsFolder

from _bad_input import Case, run_case

CASES = [
    Case("myoscale.output.check_output_folder", lambda: output.check_output_folder(""), OutputLocationError,
         "non-empty path"),
    Case("myoscale.output.check_output_folder", lambda: output.check_output_folder(3), OutputLocationError,
         "output folder"),
    Case("myoscale.output.check_output_folder", lambda: output.check_output_folder(".", ["a/b"]), InputError,
         "file name"),
    Case("myoscale.output.ResultsFolder", lambda: ResultsFolder(None), OutputLocationError, "output folder"),
    Case("myoscale.output.OutputLocationError", lambda: ResultsFolder(""), OutputLocationError, "non-empty"),
    Case("myoscale.demo.run_demo", lambda: demo.run_demo(""), OutputLocationError, "non-empty path"),
]

EXEMPT = {
    "myoscale.cli.main": "exits with a status instead of raising; tests/python/test_cli.py covers its bad input",
    "myoscale.output.verify_folder": "reports problems as a list; tests/python/test_output.py",
    "myoscale.plots.new_figure": "passes its keywords to matplotlib's Figure, which checks them",
    "myoscale.plots.colormap": "a name lookup in matplotlib's registry, which names the bad name",
    "myoscale.plots.excitation.fhn_cable_figure": "draws the CableResult of a validated solve (the demo's)",
}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)
