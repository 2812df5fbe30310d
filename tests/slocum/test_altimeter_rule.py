"""The firmware runs the altimeter (augdrake/slocum/altimeter.py, docs/slocum-firmware-rules.md):
with c_alt_time left at sensors_in's -1, a yo with an altitude target pings near the bottom and
turns at its target altitude, over a flat bottom and over the shipped Woods Hole DEM; the stock
R10.5 yo mission (stock.mi + yo10.ma) does the same."""

import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from seafloor_runs import (MI_HEAD, altimeter_pings, dive_inflections, fly,  # noqa: E402
                           write_card)

from augdrake.slocum.mission import load_mission  # noqa: E402

STOCK = "slocum/twr_r10.5/target-glider-electric-200"
ASHUMET = (41.635, -70.5345)          # next to the stock goto_l10.ma waypoints


def _x_alt_time_underwater(cols):
    return set(np.unique(cols["x_alt_time"][cols["m_depth"] > 2.5]).round(2))


def test_yo_over_flat_bottom_turns_at_its_target_altitude(tmp_path):
    # 12 m dive target, 3 m altitude target, 10 m of water: the altitude must turn it
    v, cols, log, out = fly(tmp_path, write_card(tmp_path / "card", dive=12, alt=3),
                            duration=1200)
    turns = dive_inflections(log)
    assert len(turns) >= 5
    # the turn: m_altitude <= 3 m at a 4 s cycle (~0.7 m per cycle), seen from the hull's CB
    assert all(6.3 <= d <= 7.9 for d in turns), turns
    assert v["seafloor_contacts"] == 0 and v["min_bottom_clearance_m"] > 0.5
    assert v["max_depth_m"] < 9.3                     # the bottom of the turn, 0.6 m above
    # pings near the bottom only: never while climbing or shallower than u_alt_min_depth
    pings = altimeter_pings(out)
    assert 30 <= len(pings) <= 200 and pings[:, 2].sum() >= 20
    on = np.isin(np.round(cols["t"]), np.round(pings[:, 0]))
    assert np.all(cols["m_depth"][on] >= 1.5)
    # the firmware's spacing: -1 off (climbs), 0 as fast as possible (10 m of water leaves no
    # time for reduced-usage pauses: the first fix is within 15 s of the turn)
    assert _x_alt_time_underwater(cols) == {-1.0, 0.0}
    # accepted readings: status 0, water depth near the 10 m bottom (a slant beam reads long)
    good = cols["m_altimeter_status"] == 0
    assert good.any()
    assert np.all(np.abs(cols["m_water_depth"][good] - 10.0) < 1.0)
    assert np.all(cols["c_alt_time"] == -1.0)         # the mission never set it


def test_reduced_usage_pauses_the_altimeter_in_deeper_water(tmp_path):
    # 25 m of water, 3 m altitude target: after a fix the firmware waits u_alt_measure_fraction
    # (0.5) of the time till the turn; with u_alt_reduced_usage_mode 0 it pings all the way down
    turns, pings, spacing = {}, {}, {}
    for mode in (1, 0):
        card = write_card(tmp_path / f"card{mode}", dive=30, alt=3)
        card.write_text(f"sensor: u_alt_reduced_usage_mode(bool) {mode}\n" + card.read_text())
        (tmp_path / f"run{mode}").mkdir()
        v, cols, log, out = fly(tmp_path / f"run{mode}", card, duration=900,
                                bathymetry="{flat_depth_m: 25}")
        turns[mode], pings[mode] = dive_inflections(log), len(altimeter_pings(out))
        spacing[mode] = _x_alt_time_underwater(cols)
        assert v["seafloor_contacts"] == 0
        if mode == 1:
            # each pause, set on the cycle a reading is accepted: 0.5 x the time till the turn,
            # the nearer of 30 m depth and 3 m altitude at max(m_depth_rate, 0.19 m/s)
            x = cols["x_alt_time"]
            first = np.flatnonzero((x[1:] > 0) & (x[:-1] <= 0)) + 1
            assert len(first) >= 2
            for i in first:
                till = min(30.0 - cols["m_depth"][i], cols["m_altitude"][i] - 3.0) / max(
                    cols["m_depth_rate"][i], 0.19)
                assert cols["m_altimeter_status"][i] == 0
                assert x[i] == pytest.approx(0.5 * till, rel=1e-5)   # dba: 4-byte floats
    for mode in (0, 1):
        assert len(turns[mode]) >= 2 and all(21.3 <= d <= 22.9 for d in turns[mode])
    assert spacing[0] == {-1.0, 0.0}
    waits = sorted(x for x in spacing[1] if x > 0)
    assert waits and 15.0 < waits[-1] < 60.0           # half of ~100 s till the turn at most
    assert pings[1] < 0.8 * pings[0]


def test_no_altitude_target_keeps_the_altimeter_off(tmp_path):
    # the same yo without an altitude target dives to its 8 m depth target, no pings at all
    v, cols, log, out = fly(tmp_path, write_card(tmp_path / "card", dive=8, alt=-1),
                            duration=600)
    assert np.all(cols["x_alt_time"] == -1.0)
    assert len(altimeter_pings(out)) == 0
    assert all(8.0 <= d <= 9.0 for d in dive_inflections(log))   # 0.9 m a cycle


def test_mission_c_alt_time_is_obeyed(tmp_path):
    # a mission's own c_alt_time >= 0 (the lab test `put c_alt_time 0`) overrides the rule
    v, cols, log, out = fly(tmp_path, write_card(tmp_path / "card", dive=8, alt=-1,
                                                 sensors_in="    b_arg: c_alt_time(sec) 0"),
                            duration=300)
    assert len(altimeter_pings(out)) >= 300 / 4 - 2


def test_yo_over_the_woods_hole_dem_turns_above_the_bottom(tmp_path):
    # 30 m dive target in 13-16 m of water: only the altitude target can turn it
    v, cols, log, out = fly(tmp_path, write_card(tmp_path / "card", dive=30, alt=3),
                            bathymetry="{}", duration=1500)
    turns = dive_inflections(log)
    assert len(turns) >= 8
    _turned_by_altitude(v, cols, log)
    assert altimeter_pings(out)[:, 2].sum() >= 20


def _turned_by_altitude(v, cols, log):
    """All dives but one turn 1.5-4 m above the bottom (m_water_depth - m_depth when the dive
    ends). The exception is real: a dropped ping (2 %) close to the bottom breaks the three
    good readings in a row the firmware needs, and inside the altimeter's 2 m minimum range no
    reading comes back, so that dive ends on the bottom (and its hover timeout climbs it off).
    The seafloor stops it there: it never passes through."""
    t_turn = [float(ln.split()[1]) for ln in log if "(dive half" in ln]
    above = []
    for t in t_turn:
        i = int(np.argmin(np.abs(cols["t"] - t)))
        above.append(cols["m_water_depth"][i] - cols["m_depth"][i])
    by_altitude = [a for a in above if 1.5 <= a <= 4.0]
    assert len(by_altitude) >= len(above) - 1, above
    assert v["seafloor_contacts"] <= 1 and v["min_bottom_clearance_m"] > -0.02


def _stock_card(shared_data, tmp_path, waypoints=None):
    """The stock flight card as shipped (missions + mafiles), optionally with goto_l10.ma's
    waypoints moved (the only tweak: they are at Ashumet, off the Woods Hole DEM)."""
    card = tmp_path / "card"
    for sub in ("missions", "mafiles"):
        shutil.copytree(shared_data / STOCK / sub, card / sub)
    if waypoints is not None:
        p = card / "mafiles" / "goto_l10.ma"
        text = p.read_text()
        wpts = "\n".join(f"{x:.4f} {y:.4f}" for x, y in waypoints)
        p.write_text(re.sub(r"<start:waypoints>.*<end:waypoints>",
                            f"<start:waypoints>\n{wpts}\n<end:waypoints>", text, flags=re.S))
    return card / "missions" / "stock.mi"


def test_stock_yo_mission_over_flat_bottom(shared_data, tmp_path):
    """As shipped (2 % ping dropout). At the commanded -26 deg dive pitch (0.2 m/s down, ~0.8 m
    a 4 s ping) only ~3 pings lie between ~4 m altitude and the altimeter's 2 m minimum range,
    and the firmware needs 3 good in a row: a dropped ping there (this seed: ping 168 at 672 s,
    ping 249 at 996 s) leaves the dive to the bottom, where the glider rests (never through)
    until the hover timeout climbs it off. Every other dive turns on its altitude."""
    mi = _stock_card(shared_data, tmp_path)
    v, cols, log, out = fly(tmp_path, mi, duration=1800, origin=ASHUMET)
    bottom = 10.0
    turns = dive_inflections(log)
    landed = [d for d in turns if d > 9.3]
    assert len(turns) >= 5 and all(6.3 <= d <= 7.9 or d > 9.3 for d in turns), turns
    assert len(landed) <= 2 and v["seafloor_contacts"] == len(landed)
    assert v["min_bottom_clearance_m"] > -0.02            # rests on the bottom, never through
    # each landing follows a dropped ping within its last pings before the 2 m minimum range
    # (2-6 m above the bottom: ~5 pings at 0.8 m a ping), where a return was due
    pings = altimeter_pings(out)
    depth_at = np.interp(pings[:, 0], cols["t"], cols["m_depth"])
    dropped = pings[(pings[:, 2] == 0) & (bottom - depth_at >= 2.0) &
                    (bottom - depth_at <= 6.0), 0]
    assert len(dropped) >= len(landed), (dropped, turns)
    assert pings[:, 2].sum() >= 20


def test_stock_yo_mission_over_flat_bottom_turns_every_dive_without_dropouts(shared_data,
                                                                             tmp_path):
    # The same flight with the altimeter's 2 % dropout off: every dive turns on its altitude,
    # so the landings above come from dropped pings alone (no geometry, render or range gap).
    _stock_yo_over_flat_bottom(shared_data, tmp_path, altimeter={"dropout": 0.0})


def _stock_yo_over_flat_bottom(shared_data, tmp_path, altimeter):
    mi = _stock_card(shared_data, tmp_path)
    m = load_mission(mi)
    yo = next(b for b in m.behaviors if b.name == "yo")
    assert (yo.value("d_target_depth"), yo.value("d_target_altitude")) == (12, 3)
    assert not any(b.name == "sensors_in" and "c_alt_time" in b.args and
                   b.args["c_alt_time"].origin != "default" for b in m.behaviors)
    v, cols, log, out = fly(tmp_path, mi, duration=1800, origin=ASHUMET, altimeter=altimeter)
    turns = dive_inflections(log)
    assert len(turns) >= 5 and all(6.3 <= d <= 7.9 for d in turns), turns
    assert v["seafloor_contacts"] == 0 and v["max_depth_m"] < 9.3
    assert altimeter_pings(out)[:, 2].sum() >= 20


def test_stock_yo_mission_over_the_woods_hole_dem(shared_data, tmp_path):
    # the stock waypoint box moved into Buzzards Bay (13-16 m of water)
    box = [(-7041.40, 4132.70), (-7041.25, 4132.70), (-7041.25, 4132.80), (-7041.40, 4132.80)]
    mi = _stock_card(shared_data, tmp_path, box)
    v, cols, log, out = fly(tmp_path, mi, bathymetry="{}", duration=1800)
    assert len(dive_inflections(log)) >= 5
    _turned_by_altitude(v, cols, log)
    assert altimeter_pings(out)[:, 2].sum() >= 20


DRIFT_MI = MI_HEAD.format(abend="") + """behavior: drift_at_depth
    b_arg: start_when(enum) 0
    b_arg: target_depth(m) 40
    b_arg: target_altitude(m) 8
    b_arg: alt_time(s) 8
    b_arg: target_deadband(m) 2
behavior: sensors_in
"""


def test_drift_at_depth_hovers_at_its_altitude_with_its_own_ping_spacing(tmp_path):
    # 40 m depth target in 25 m of water: the 8 m altitude target sets the hover depth
    # (x_target_hover_depth), the pings come every alt_time (8 s)
    (tmp_path / "card" / "missions").mkdir(parents=True)
    (tmp_path / "card" / "mafiles").mkdir()
    mi = tmp_path / "card" / "missions" / "drift.mi"
    mi.write_text(DRIFT_MI)
    v, cols, log, out = fly(tmp_path, mi, duration=900, bathymetry="{flat_depth_m: 25}")
    assert any("hovering at" in ln for ln in log)
    late = cols["t"] > 200
    assert np.all(np.abs(cols["m_depth"][late] - 17.0) < 2.5)
    assert v["seafloor_contacts"] == 0 and v["max_depth_m"] < 20.0
    assert np.all(cols["x_alt_time"][cols["m_depth"] > 2.5] == 8.0)
    t = altimeter_pings(out)[:, 0]
    assert np.all(np.diff(t[t > 100]) == 8.0)
