"""Bad vehicle files: one-line errors naming file, line and key; CLI exit status 2."""

import subprocess
import sys
from pathlib import Path

import pytest

from augdrake.errors import InputError
from augdrake.vehicles.params import DATA_DIR, load_vehicle

GOOD = (DATA_DIR / "verification.yaml").read_text()


def write(tmp_path, text, name="bad.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_shipped_vehicles_load():
    v = load_vehicle("verification")
    assert v.mass.hull_mass_kg == 48.2 and v.hull.length_m == 2.0
    f = load_vehicle("field")
    assert f.added_mass.explicit.Z_wdot_kg == -48.57


def test_a_vehicle_loaded_again_is_a_new_object_of_the_file_as_it_is(tmp_path):
    """load_vehicle parses a file's content once: each call gets its own copy, and a file
    rewritten (same size, at once) is read anew."""
    p = write(tmp_path, GOOD, "v.yaml")
    a, b = load_vehicle(p), load_vehicle(p)
    assert a == b and a is not b and a.mass is not b.mass
    a.mass.hull_mass_kg = 1.0
    assert load_vehicle(p).mass.hull_mass_kg == 48.2
    write(tmp_path, GOOD.replace("hull_mass_kg: 48.2", "hull_mass_kg: 48.3"), "v.yaml")
    assert load_vehicle(p).mass.hull_mass_kg == 48.3
    write(tmp_path, GOOD.replace("hull_mass_kg: 48.2", "hull_mass_kg: heavy"), "v.yaml")
    with pytest.raises(InputError, match="expected a number"):
        load_vehicle(p)


def test_unknown_key_names_file_line_and_key(tmp_path):
    p = write(tmp_path, GOOD.replace("  battery_mass_kg: 7.8", "  battery_mass_kg: 7.8\n  batery_x_m: 1"))
    with pytest.raises(InputError) as e:
        load_vehicle(p)
    msg = str(e.value)
    line = next(i for i, l in enumerate(p.read_text().splitlines(), 1) if "batery_x_m" in l)
    assert msg.startswith(f"{p}:{line}: mass.batery_x_m: unknown key")


def test_missing_key(tmp_path):
    p = write(tmp_path, GOOD.replace("  cg_below_cb_m: 0.0054\n", ""))
    with pytest.raises(InputError, match=r"mass\.cg_below_cb_m: missing required key"):
        load_vehicle(p)


def test_wrong_type_and_negative_mass(tmp_path):
    p = write(tmp_path, GOOD.replace("hull_mass_kg: 48.2", "hull_mass_kg: heavy"))
    with pytest.raises(InputError, match=r"mass\.hull_mass_kg: expected a number, got 'heavy'"):
        load_vehicle(p)
    p = write(tmp_path, GOOD.replace("hull_mass_kg: 48.2", "hull_mass_kg: -48.2"))
    with pytest.raises(InputError, match=r"mass\.hull_mass_kg: must be > 0, got -48.2"):
        load_vehicle(p)


def test_servo_limits_cross_check(tmp_path):
    p = write(tmp_path, GOOD.replace("{min: -0.03, max: 0.03,", "{min: 0.03, max: -0.03,"))
    with pytest.raises(InputError, match=r"actuators\.battery_position_m\.min: min \(0.03\) must be < max"):
        load_vehicle(p)


def test_yaml_syntax_error_has_line(tmp_path):
    p = write(tmp_path, GOOD.replace("hull:\n", "hull: [\n"))
    with pytest.raises(InputError, match=rf"{p}:\d+: YAML syntax error"):
        load_vehicle(p)


@pytest.mark.parametrize("edit", [
    ("hull_mass_kg: 48.2", "hull_mass_kg: -1"),
    ("  battery_mass_kg: 7.8\n", ""),
    ("hull_mass_kg: 48.2", "hull_mass_kg: [1, 2]"),
])
def test_cli_one_line_error_exit_2(tmp_path, edit):
    p = write(tmp_path, GOOD.replace(*edit))
    r = subprocess.run([sys.executable, "-m", "augdrake.cli.main", "linearize", str(p)],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(p) in lines[0] and "mass." in lines[0]


def test_cli_missing_vehicle_file(tmp_path):
    r = subprocess.run([sys.executable, "-m", "augdrake.cli.main", "linearize",
                        str(tmp_path / "nope.yaml")], capture_output=True, text=True)
    assert r.returncode == 2 and "no such vehicle file" in r.stderr
    assert Path(tmp_path / "nope.yaml").name in r.stderr


def test_a_lateral_cg_that_lists_the_glider_on_its_side(tmp_path):
    p = write(tmp_path, GOOD.replace("  cg_below_cb_m: 0.0054\n",
                                     "  cg_below_cb_m: 0.0054\n  cg_lateral_m: -0.006\n"))
    with pytest.raises(InputError) as e:
        load_vehicle(p)
    msg = str(e.value)
    line = next(i for i, l in enumerate(p.read_text().splitlines(), 1) if "cg_lateral_m" in l)
    assert msg.startswith(f"{p}:{line}: mass.cg_lateral_m:") and "45 deg" in msg
    p = write(tmp_path, GOOD.replace("  cg_below_cb_m: 0.0054\n",
                                     "  cg_below_cb_m: 0.0054\n  cg_lateral_m: 0.0003\n"))
    assert load_vehicle(p).mass.cg_lateral_m == 0.0003
