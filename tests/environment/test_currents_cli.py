"""`augdrake currents predict|plot` on the real station file and the default scenario."""

import json
import subprocess
import sys


def test_predict_pollock_rip_flood_peak(test_data):
    """Data README regression: on 2021-04-10 Pollock Rip peaks at +2.20 kn at 22:54 UTC."""
    r = subprocess.run([sys.executable, "-m", "augdrake.cli.main", "currents", "predict",
                        str(test_data / "tidal" / "harmonic_current_stations.yaml"),
                        "ACT1616_1", "--start", "2021-04-10T22:00:00Z", "--hours", "2",
                        "--step-min", "1", "--nodal", "file", "--json"],
                       capture_output=True, text=True, check=True)
    rows = json.loads(r.stdout)
    best = max(rows, key=lambda row: row["speed_major_m_s"])
    assert abs(best["speed_major_m_s"] / 0.514444 - 2.20) < 0.01
    # The README's 22:54 is on a 6 min grid; the flat peak is within a grid step of it.
    assert "2021-04-10T22:50:00Z" <= best["time"] <= "2021-04-10T22:58:00Z"


def test_plot_default_scenario_current(tmp_path):
    png = tmp_path / "c.png"
    subprocess.run([sys.executable, "-m", "augdrake.cli.main", "currents", "plot", "--out",
                    str(png), "--days", "0.5"], check=True, capture_output=True)
    assert png.stat().st_size > 10_000
