"""Out-of-range numbers on the command line are argparse's one-line usage error (exit status
2) naming the option, before anything is built or run; the Python API refuses them too."""

import pytest

from augdrake.cli.main import main
from augdrake.errors import InputError


@pytest.mark.parametrize("argv, message", [
    (["simulate", "--duration", "-5"], "argument --duration: must be > 0, got -5"),
    (["simulate", "--duration", "0"], "argument --duration: must be > 0, got 0"),
    (["simulate", "--duration", "inf"], "argument --duration: expected a finite number, got inf"),
    (["simulate", "--seed", "-1"], "argument --seed: must be >= 0, got -1"),
    (["simulate", "--seed", "1.5"], "argument --seed: expected an integer, got '1.5'"),
    (["simulate", "--realtime", "-2"], "argument --realtime: must be >= 0, got -2"),
    (["console", "--rate", "-1"], "argument --rate: must be >= 0, got -1"),
    (["batch", "s.yaml", "--workers", "0"], "argument --workers: must be > 0, got 0"),
    (["mission", "run", "x.mi", "--start", "41,-70", "--hours", "-1"],
     "argument --hours: must be > 0, got -1"),
    (["mission", "run", "x.mi", "--start", "41,-70", "--duration", "0"],
     "argument --duration: must be > 0, got 0"),
    (["currents", "plot", "--depth", "-3"], "argument --depth: must be >= 0, got -3"),
    (["linearize", "--density", "0"], "argument --density: must be > 0, got 0"),
])
def test_out_of_range_options_are_usage_errors(argv, message, capsys, tmp_path,
                                               monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    prog = " ".join(argv[:2] if argv[0] in ("mission", "currents") else argv[:1])
    assert capsys.readouterr().err.strip().splitlines()[-1] == \
        f"augdrake {prog}: error: {message}"
    assert not list(tmp_path.iterdir())         # nothing was written


def test_run_scenario_refuses_a_non_positive_duration(tmp_path):
    from augdrake.run import run_scenario
    from augdrake.scenario import load_scenario
    with pytest.raises(InputError, match="duration_s: the run's duration must be a finite "
                                         "number of seconds > 0, got -5"):
        run_scenario(load_scenario(), tmp_path / "out", duration_s=-5.0)
    assert not (tmp_path / "out").exists()


def test_an_output_folder_that_cannot_be_made_is_one_line(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert main(["simulate", "--duration", "60", "--out", str(blocker / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"augdrake simulate: error: {blocker / 'out'}: Not a directory"]


def test_version_from_the_package_metadata(capsys):
    from importlib.metadata import version
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out == f"augdrake {version('augdrake')}\n"
