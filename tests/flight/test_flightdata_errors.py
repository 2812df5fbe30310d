"""Bad flight CSVs: one clear line naming the column/row, exit status 2."""

import numpy as np
import pytest

from augdrake.cli.main import main

HEADER = "time,sci_water_pressure,m_pitch,m_battpos,m_ballast_pumped,m_fin,rho_insitu"


def _write(tmp_path, header=HEADER, rows=None, name="bad.csv"):
    if rows is None:
        t = 1.0e9 + np.arange(200.0)
        rows = [f"{ti:.1f},{0.1 + 0.01 * i:.3f},-0.4,0.3,-230,0.0,1025.0"
                for i, ti in enumerate(t)]
    p = tmp_path / name
    p.write_text(header + "\n" + "\n".join(rows) + "\n")
    return p


def _run(capsys, path, tmp_path):
    code = main(["validate", str(path), "--vehicle", "field", "--mode", "kinematic"])
    err = capsys.readouterr().err.strip()
    return code, err


def test_missing_required_column(tmp_path, capsys):
    p = _write(tmp_path, header=HEADER.replace("m_pitch", "m_pitchx"))
    code, err = _run(capsys, p, tmp_path)
    assert code == 2 and len(err.splitlines()) == 1
    assert "pitch" in err and "missing required column" in err and "bad.csv:1" in err


def test_all_nan_series(tmp_path, capsys):
    t = 1.0e9 + np.arange(200.0)
    rows = [f"{ti:.1f},{0.1 + 0.01 * i:.3f},-0.4,0.3,nan,0.0,1025.0" for i, ti in enumerate(t)]
    code, err = _run(capsys, _write(tmp_path, rows=rows), tmp_path)
    assert code == 2 and "m_ballast_pumped" in err and "all NaN" in err


def test_time_backwards_names_the_row(tmp_path, capsys):
    t = 1.0e9 + np.arange(200.0)
    t[50] = t[48]
    rows = [f"{ti:.1f},{0.1 + 0.01 * i:.3f},-0.4,0.3,-230,0.0,1025.0" for i, ti in enumerate(t)]
    code, err = _run(capsys, _write(tmp_path, rows=rows), tmp_path)
    assert code == 2 and "backwards" in err and "bad.csv:52" in err


def test_unknown_unit(tmp_path, capsys):
    p = _write(tmp_path, header=HEADER.replace("m_battpos", "m_battpos [furlong]"))
    code, err = _run(capsys, p, tmp_path)
    assert code == 2 and "unknown unit 'furlong'" in err and "m_battpos" in err


def test_units_in_header_are_converted(tmp_path):
    from augdrake.io.flightdata import read_flight_csv
    p = _write(tmp_path, header=HEADER.replace("m_pitch", "m_pitch [deg]")
               .replace("sci_water_pressure", "sci_water_pressure (dbar)"))
    d = read_flight_csv(p)
    assert d.pitch[0] == pytest.approx(np.radians(-0.4))
    assert d.pressure[0] == pytest.approx(0.1 * 1e4)
    assert d.battery[0] == pytest.approx(0.3 * 0.0254)
    assert d.pumped[0] == pytest.approx(-230e-6)


def test_optional_columns_may_be_missing(tmp_path):
    from augdrake.io.flightdata import read_flight_csv
    hdr = "time,m_pressure,m_pitch,m_de_oil_vol"
    t = 1.0e9 + np.arange(50.0)
    rows = [f"{ti:.1f},{0.1 + 0.01 * i:.3f},-0.4,-230" for i, ti in enumerate(t)]
    d = read_flight_csv(_write(tmp_path, header=hdr, rows=rows), default_density=1025.0)
    assert np.all(d.battery == 0) and np.all(d.density == 1025.0)
    with pytest.raises(Exception, match="density"):
        read_flight_csv(_write(tmp_path, header=hdr, rows=rows, name="b2.csv"))


def _rows(pitch="-0.4", pressure=None, cut=None):
    t = 1.0e9 + np.arange(200.0)
    rows = [f"{ti:.1f},{0.1 + 0.01 * i:.3f},{pitch},0.3,-230,0.0,1025.0" for i, ti in enumerate(t)]
    if pressure is not None:
        rows[50] = rows[50].replace(f",{0.1 + 0.5:.3f},", f",{pressure},")
    if cut is not None:
        rows[cut] = ",".join(rows[cut].split(",")[:4])
    return rows


@pytest.mark.parametrize("rows,line,fragment", [
    (_rows(pressure="1e300"), 52, "sci_water_pressure: 1e300 [bar] is not a plausible pressure"),
    (_rows(pitch="-23.5"), 2, "m_pitch: -23.5 [rad] is not a plausible pitch (+-90 deg; degrees "
                              "in a radians column? label it [deg])"),
    (_rows(cut=120), 122, "row has 4 cells, the header 7"),
])
def test_implausible_values_and_short_rows_name_the_row(tmp_path, capsys, rows, line, fragment):
    p = _write(tmp_path, rows=rows)
    code, err = _run(capsys, p, tmp_path)
    assert code == 2 and len(err.splitlines()) == 1
    assert f"error: {p}:{line}:" in err and fragment in err, err


def test_pitch_in_degrees_reads_when_labelled(tmp_path):
    from augdrake.io.flightdata import read_flight_csv
    p = _write(tmp_path, header=HEADER.replace("m_pitch", "m_pitch [deg]"),
               rows=_rows(pitch="-23.5"))
    assert read_flight_csv(p).pitch[0] == pytest.approx(np.radians(-23.5))
