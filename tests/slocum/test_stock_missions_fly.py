"""Issue 21, Done-when 1: the stock release-10.5 missions that fly, flown as shipped for 2 h of
simulated time (kinematic slocum_shallow, 200 m flat bottom, at Ashumet next to the stock
goto_l10.ma waypoints; the two word-for-word twins of other missions for 10 min), each with the
outcome its own file is written for: yo counts, waypoints and surfacings for the flight
missions, the named abort or the normal end where the mission is built to end (its abend
overtime, surface end_action 0, nocop's cop-tickle test).

The nine loadmission files (no behaviors) set sensors only and do not fly; breadcr.mi is refused
by the parser (it reads goto_l99.ma/yo99.ma, which the glider writes at the under-ice abort);
both are covered in test_firmware_tables.py."""

import re
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from seafloor_runs import fly  # noqa: E402

from augdrake.errors import InputError  # noqa: E402
from augdrake.slocum.mission import load_mission  # noqa: E402

CARD = Path("slocum") / "twr_r10.5" / "target-glider-electric-200"
ASHUMET = (41.635, -70.5345)          # goto_l10.ma waypoint 0 (41 38.106 N, 70 32.064 W)
TWO_HOURS = 7200.0
SURFACE = 0.5                         # m: deeper than this is a dive

# What each mission does in 2 h, from the mission's own text (quoted in the reason):
#   end: "duration" (still flying at 2 h) or the MISSION ENDED status name and its time window
#   min_inflections / waypoints / surfacings: at least this many; depth: (min, max) of max depth
FLY = {
    # stock.mi: goto_list goto_l10.ma + yo10.ma (3-12 m), surfacing every waypoint
    "stock": dict(end="duration", min_inflections=30, waypoints=4, surfacings=4,
                  depth=(10.0, 14.0)),
    # thrstock.mi: the same list with the thruster yo15.ma (3-12 m)
    "thrstock": dict(end="duration", min_inflections=4, waypoints=2, surfacings=2,
                     depth=(10.0, 16.0)),
    # bathtub.mi: drift_at_depth drift_10.ma at 15 m, surfacing at each waypoint
    "bathtub": dict(end="duration", min_inflections=0, waypoints=2, surfacings=4,
                    depth=(13.0, 19.0)),
    # recov.mi: goto_list goto_l98.ma with a 3-90 m yo (20 m altitude over 200 m of water)
    "recov": dict(end="duration", min_inflections=2, waypoints=5, surfacings=4,
                  depth=(85.0, 93.0)),
    # hold.mi (lastgasp.mi is its twin): watch circle 10 m / 100 m round the start, overtime
    # off: drift out at the surface, goto_wpt back with a 3-20 m yo, surface inside
    "hold": dict(end="duration", min_inflections=2, waypoints=0, surfacings=2,
                 depth=(18.0, 23.0)),
    # nofly.mi: "Leaves the glider on the surface with periodic GPS checks ... does not dive"
    "nofly": dict(end="duration", min_inflections=0, waypoints=0, surfacings=3,
                  depth=(0.0, SURFACE)),
    # initial.mi (pausehld.mi is its twin): waits at the surface inside the 100 m outer watch
    # circle round the start (no current here to carry it out) until its abend overtime 3600 s
    "initial": dict(end=("MS_ABORT_OVERTIME", 3600, 3700), min_inflections=0, waypoints=0,
                    surfacings=1, depth=(0.0, SURFACE)),
    # attcal.mi: compass_cal, then yo; abend overtime 4200 s ends it
    "attcal": dict(end=("MS_ABORT_OVERTIME", 4200, 4400), min_inflections=16, waypoints=0,
                   surfacings=1, depth=(25.0, 34.0)),
    # freewig.mi: "fully negative ... and fully positive buoyancy" wiggles (2 yos to 90 m), then a
    # surface with end_action 0 ends it
    "freewig": dict(end=("MS_COMPLETED_NORMALLY", 1000, 2500), min_inflections=2, waypoints=0,
                    surfacings=1, depth=(85.0, 93.0)),
    # ini0.mi: "a single yo to 3 meters with fixed pitch battery", then surface end_action 0
    "ini0": dict(end=("MS_COMPLETED_NORMALLY", 150, 600), min_inflections=2, waypoints=0,
                 surfacings=1, depth=(2.5, 4.5)),
    # nocop.mi: "Sends the glider to deepest depth and it should come back in 3 minutes for no
    # cop tickle" (abend no_cop_tickle_for 180 s)
    "nocop": dict(end=("MS_ABORT_NO_TICKLE", 180, 240), min_inflections=0, waypoints=0,
                  surfacings=0, depth=(5.0, 25.0)),
    # status.mi: "Samples all the input sensors, makes sure we are at the surface and exits"
    "status": dict(end=("MS_COMPLETED_NORMALLY", 60, 360), min_inflections=0, waypoints=0,
                   surfacings=1, depth=(0.0, SURFACE)),
}
# Two stock missions are the same flight as another one, word for word once comments are
# stripped (test_twins_are_the_same_flight): flown for 10 min only, to keep the suite short,
# and there they sit at the surface (the twin's first hour is drifting out of the watch circle).
TWINS = {"lastgasp": "hold", "pausehld": "initial"}
TEN_MIN = 600.0
AT_SURFACE = dict(end="duration", min_inflections=0, waypoints=0, surfacings=1,
                  depth=(0.0, SURFACE))
# astock.mi is stock.mi with autoballast (yo14.ma: d/c_use_bpump 0, d_bpump_value 300 "Total amt
# of ballast, stored as C_AUTOBALLAST_VOLUME"): it should yo 7-30 m round goto_l10.ma.
ASTOCK = dict(end="duration", min_inflections=10, waypoints=2, surfacings=2, depth=(25.0, 32.0))


def _params():
    out = [pytest.param(n, want, id=n) for n, want in FLY.items()]
    out += [pytest.param(n, AT_SURFACE, id=n) for n in TWINS]
    out.append(pytest.param("astock", ASTOCK, id="astock"))
    return out


def _end(log):
    for ln in log:
        if m := re.search(r"^\S+\s+([\d.]+) MISSION ENDED status -?\d+ (\w+)", ln):
            return m.group(2), float(m.group(1))
    return None, None


@pytest.mark.parametrize("name,want", _params())
def test_stock_mission_flies_two_hours(shared_data, tmp_path, name, want):
    mi = shared_data / CARD / "missions" / f"{name}.mi"
    load_mission(mi, shared_data / CARD / "mafiles").require_behaviors()
    duration = TEN_MIN if name in TWINS else TWO_HOURS
    v, cols, log, _ = fly(tmp_path, mi, duration=duration, origin=ASHUMET,
                          vehicle="slocum_shallow", kinematic=True,
                          bathymetry="{flat_depth_m: 200}")
    end, t_end = _end(log)
    if want["end"] == "duration":
        assert end is None and v["aborts"] == 0, (end, t_end)
        assert cols["t"][-1] >= duration - 10.0
    else:
        status, lo, hi = want["end"]
        assert (end, v["aborts"]) == (status, int(status != "MS_COMPLETED_NORMALLY")), end
        assert lo <= t_end <= hi, t_end
    assert v["inflections"] >= want["min_inflections"], v["inflections"]
    assert v["waypoints_reached"] >= want["waypoints"], v["waypoints_reached"]
    assert v["surfacings"] >= want["surfacings"], v["surfacings"]
    lo, hi = want["depth"]
    assert lo <= v["max_depth_m"] <= hi, v["max_depth_m"]
    # never near the 200 m bottom: every mission's target is far above it
    assert v["seafloor_contacts"] == 0 and v["min_bottom_clearance_m"] > 100.0


def test_flying_set_is_every_stock_mission_with_behaviors(shared_data):
    """The parametrization covers every stock mission the parser accepts for flight; the rest
    are loadmission files or refused with the parser's reason."""
    flying, rest = set(), {}
    for mi in sorted((shared_data / CARD / "missions").glob("*.mi")):
        try:
            m = load_mission(mi, shared_data / CARD / "mafiles")
            m.require_behaviors()
            flying.add(mi.stem)
        except InputError as e:
            rest[mi.stem] = str(e)
    assert flying == set(FLY) | set(TWINS) | {"astock"}
    assert len(rest) == 10
    assert "goto_l99.ma, which the glider writes itself" in rest["breadcr"]


def _flight_text(path: Path) -> list[str]:
    lines = (re.sub(r"#.*", "", ln).split() for ln in path.read_text().splitlines())
    return [" ".join(w) for w in lines if w]


@pytest.mark.parametrize("name,twin", TWINS.items())
def test_twins_are_the_same_flight(shared_data, name, twin):
    d = shared_data / CARD / "missions"
    assert _flight_text(d / f"{name}.mi") == _flight_text(d / f"{twin}.mi")
