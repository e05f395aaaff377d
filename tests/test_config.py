"""Configuration errors: named key, value and what is allowed; exit code 2
before any compute (tier 1)."""

import importlib.metadata
import os
import subprocess
import sys

import pytest

from smoothflow.cases import CASES
from smoothflow.cli import main, resolve
from smoothflow.params import ConfigError, make


def test_defaults_build_for_every_case():
    for name, (_, cls) in CASES.items():
        p = make(cls, {})
        assert p.end_time > 0 and p.dim in (2, 3), name


def test_values_from_strings_are_typed():
    p = make(
        CASES["dam_break"][1],
        {"resolution": "30", "alpha": "0.05", "viscosity": "morris", "lam": "none"},
    )
    assert p.resolution == 30 and p.alpha == 0.05 and p.viscosity == "morris" and p.lam is None


def test_every_problem_reported_at_once():
    with pytest.raises(ConfigError) as exc:
        make(
            CASES["dam_break"][1],
            {"resolutoin": "30", "alpha": "-1", "kernel": "wendland", "cfl": "fast"},
        )
    text = str(exc.value)
    assert len(exc.value.problems) == 4
    assert "unknown key 'resolutoin'; did you mean 'resolution'?" in text
    assert "alpha = -1.0: out of range; must be >= 0.0" in text
    assert "kernel = 'wendland': not allowed; one of cubic" in text
    assert "cfl = 'fast': expected float" in text


def test_config_file_and_set_precedence(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('case = "hydrostatic"\nresolution = 12\nend_time = 0.5\n')
    case, p = resolve(None, str(cfg), ["end_time=0.25"])
    assert case == "hydrostatic" and p.resolution == 12 and p.end_time == 0.25


def test_bad_toml_is_a_clear_error(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("resolution = = 3\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        resolve(None, str(cfg), [])


def test_cli_exit_code_2_and_message(tmp_path, capsys):
    code = main(["run", "dam_break", "--set", "resolutoin=10", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 2
    assert "did you mean 'resolution'" in err
    assert not (tmp_path / "r").exists()  # nothing started


def test_cli_unknown_case(capsys):
    assert main(["run", "dam_brake"]) == 2
    assert "did you mean 'dam_break'" in capsys.readouterr().err


def test_cli_help_lists_parameters_with_units(capsys):
    assert main(["run", "dam_break", "--help"]) == 0
    out = capsys.readouterr().out
    assert "resolution" in out and "[m/s]" in out and "one of wendland_c2" not in out


def test_cli_list(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in CASES:
        assert name in out


def test_console_script_runs():
    r = subprocess.run(
        [sys.executable, "-m", "smoothflow.cli", "list"], capture_output=True, text=True
    )
    assert r.returncode == 0 and "dam_break" in r.stdout


def test_case_level_inconsistency_is_a_config_error(tmp_path, capsys):
    """Values each valid alone but not together for the case: exit 2, named."""
    assert main(["run", "channel", "--set", "dim=3", "--out", str(tmp_path / "r")]) == 2
    assert "dim = 3: the channel case is 2D" in capsys.readouterr().err


@pytest.mark.parametrize(
    "command", ["run hydrostatic --out R", "validate hydrostatic --out R", "bench"]
)
def test_threads_are_checked_by_every_command(command, tmp_path, capsys):
    """--threads outside 1..the threads numba can start: exit 2 before any work."""
    import numba

    most = numba.config.NUMBA_NUM_THREADS
    args = [str(tmp_path / "r") if a == "R" else a for a in command.split()]
    for bad in (0, most + 1):
        assert main([*args, "--threads", str(bad)]) == 2
        assert f"--threads {bad}: allowed 1 to {most}" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_values_that_clash_are_reported_with_the_others():
    with pytest.raises(ConfigError) as exc:
        make(CASES["dam_break"][1], {"alpha": "-1", "dt": "2", "end_time": "1"})
    assert exc.value.problems == [
        "alpha = -1.0: out of range; must be >= 0.0 and <= 2.0",
        "dt = 2.0 s: must be smaller than end_time = 1.0 s",
    ]
    with pytest.raises(ConfigError, match="retries = 0: on_blowup = 'rollback' needs at least one"):
        make(CASES["dam_break"][1], {"on_blowup": "rollback", "retries": 0})


def test_version_and_info(capsys):
    from smoothflow import __version__

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"smoothflow {__version__}"
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert "threading layer" in out and "compilation cache:" in out and "h5py" in out


def _tbb_installed() -> bool:
    try:
        importlib.metadata.version("tbb")
    except importlib.metadata.PackageNotFoundError:
        return False
    return True


@pytest.mark.skipif(
    not _tbb_installed(),
    reason="no tbb package in this environment (a dependency on x86_64 only)",
)
def test_info_reports_tbb_in_this_environment():
    """Where the tbb wheel is installed (a dependency on x86_64), numba must
    use it, also in a virtual environment (.ci/run tests in a fresh one),
    without the user setting any variable."""
    env = {
        k: v for k, v in os.environ.items() if k not in ("NUMBA_THREADING_LAYER", "LD_LIBRARY_PATH")
    }
    out = subprocess.run(
        [sys.executable, "-m", "smoothflow.cli", "info"],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    ).stdout
    assert "threading layer 'tbb'" in out, out
