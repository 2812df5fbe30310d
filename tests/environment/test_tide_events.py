"""NOAA max/slack event tables -> smooth signed current through every event (spec 4.2-4.4)."""
import math
import warnings

import numpy as np
import pytest

from augdrake.environment import tidal as T
from augdrake.environment.currents import TidalCurrent
from augdrake.errors import InputError


@pytest.fixture(scope="module")
def table(tide_table):
    return tide_table


@pytest.fixture(scope="module")
def events(table):
    return T.read_event_table(table)


def test_parser_reads_the_real_table(events):
    kinds = [e.kind for e in events]
    assert len(events) == 8500
    assert kinds.count("flood") == 2133 and kinds.count("ebb") == 2131
    assert kinds.count("slack") == 4236
    assert T.iso_utc(events[0].t) == "2020-01-01T03:29:00Z" and events[0].v == pytest.approx(0.39)
    assert T.iso_utc(events[-1].t) == "2022-12-31T23:56:00Z"
    floods = [e.v for e in events if e.kind == "flood"]
    assert min(floods) == pytest.approx(0.27) and max(floods) == pytest.approx(0.58)
    ebbs = [e.v for e in events if e.kind == "ebb"]
    assert max(ebbs) == pytest.approx(-0.19) and min(ebbs) == pytest.approx(-0.41)
    doubles = [(a.kind, b.kind) for a, b in zip(events, events[1:])
               if a.kind == b.kind and a.kind != "slack"]
    assert doubles.count(("flood", "flood")) == 15 and doubles.count(("ebb", "ebb")) == 13


def test_event_times_are_the_ones_strptime_reads(events, table):
    """The sliced 'YYYY-MM-DD HH:MM' parse equals strptime's on every row of the real table,
    on unpadded times (which only strptime reads) and rejects what strptime rejects."""
    from datetime import datetime, timezone

    def ref(ts):
        return datetime.strptime(ts, "%Y-%m-%d %H:%M").replace(tzinfo=timezone.utc).timestamp()
    rows = [ln.split(",")[0].strip() for ln in table.read_text().splitlines()[1:] if ln.strip()]
    assert [e.t for e in events] == [ref(ts) for ts in rows]
    assert T._gmt_minutes("2020-1-1 3:29") == ref("2020-1-1 3:29")
    for bad in ("2021-13-01 00:00", "2021-02-30 10:00", "2021-01-01 24:00", "2021-01-01 1x:00"):
        with pytest.raises(ValueError):
            T._gmt_minutes(bad)


@pytest.mark.parametrize("shape", ["cosine", "pchip"])
def test_passes_through_every_event(events, table, shape):
    tide = T.EventTide(events, shape=shape, source=str(table))
    for ev in events:
        u = tide.speed_major(ev.t)
        if ev.kind == "slack":
            assert abs(u) < 1e-9
            # a real reversal: opposite signs a minute either side (unless slack-slack)
        else:
            assert u == pytest.approx(ev.v, abs=1e-9)


def test_slacks_are_the_zero_crossings_and_peaks_are_extrema(events, table):
    tide = T.EventTide(events, source=str(table))
    t0, t1 = T.parse_utc("2021-04-01T00:00:00Z"), T.parse_utc("2021-05-01T00:00:00Z")
    crossings = T.find_slacks(tide.speed_major, t0, t1, step_s=120.0)
    slacks = [e.t for e in events if e.kind == "slack" and t0 < e.t < t1]
    assert len(crossings) == len(slacks)
    assert max(abs(a - b) for a, b in zip(crossings, slacks)) <= 1.0
    for ev in events:
        if ev.kind != "slack" and t0 < ev.t < t1:
            for dt in (-600.0, -60.0, 60.0, 600.0):
                assert abs(tide.speed_major(ev.t + dt)) <= abs(ev.v) + 1e-12
    # not a triangle wave: at a quarter of a slack -> max interval the cosine shape is at
    # sin(pi/8) = 38 % of the peak, a straight line would be at 25 %
    k = next(i for i, e in enumerate(events) if e.kind == "slack" and events[i + 1].kind != "slack"
             and e.t > t0)
    a, b = events[k], events[k + 1]
    assert tide.speed_major(a.t + 0.25 * (b.t - a.t)) == pytest.approx(b.v * math.sin(math.pi / 8))


def test_double_maxima_do_not_cross_zero(events, table):
    tide = T.EventTide(events, shape="cosine", source=str(table))
    for a, b in zip(events, events[1:]):
        if a.kind == b.kind and a.kind != "slack":
            u = [tide.speed_major(t) for t in np.linspace(a.t, b.t, 50)]
            assert all((x > 0) == (a.v > 0) for x in u)


def test_aug_sim_start_and_flood_ebb_half_planes(events, table):
    """ROS-simulator bug 1: flood and ebb both flowed toward ~70 deg. Here the ebb at the AUG
    Sim start (2021-04-10 14:52, between ebb -29 cm/s at 14:27 and slack at 15:56) flows toward
    69 deg and the following flood toward 255 deg."""
    epoch = T.parse_utc("2021-04-10T14:52:00Z")
    cur = TidalCurrent(T.EventTide(events, source=str(table)), 255.0, 69.0, epoch)
    vn, ve, vd = cur.velocity_ned(0.0, 0, 0, 5)
    speed = math.hypot(vn, ve)
    assert 0.0 < speed < 0.29 and vd == 0.0
    assert math.degrees(math.atan2(ve, vn)) == pytest.approx(69.0)
    assert cur.speed_major(0.0) < 0
    flood_t = next(e.t for e in events if e.kind == "flood" and e.t > epoch) - epoch
    fn, fe, _ = cur.velocity_ned(flood_t, 0, 0, 5)
    assert math.degrees(math.atan2(fe, fn)) % 360 == pytest.approx(255.0)
    assert fn * vn + fe * ve < 0  # opposite half-planes


def test_outside_the_table_is_an_error(events, table):
    tide = T.EventTide(events, source=str(table))
    with pytest.raises(InputError, match="outside the event table") as e:
        tide.speed_major(T.parse_utc("2023-01-02T00:00:00Z"))
    assert e.value.file == str(table)
    zero = T.EventTide(events, extrapolate="zero")
    assert zero.speed_major(T.parse_utc("2019-06-01T00:00:00Z")) == 0.0


def _write(tmp_path, text, name="ev.csv"):
    p = tmp_path / name
    p.write_bytes(text.encode())
    return p


def test_parser_edge_cases_and_bad_files(tmp_path):
    ok = _write(tmp_path, "\ufeffDate_Time (GMT), Event, Speed (knots)\r\n"
                          "2021-01-01 00:00, slack,-\r\n2021-01-01 03:00, flood,1.0\r\n"
                          "2021-01-01 06:00, ebb,-1.2\r\n2021-01-01 09:00, slack,-\r\n")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        ev = T.read_event_table(ok)
        tide = T.EventTide(ev, source=str(ok))
    assert ev[1].v == pytest.approx(T.KNOT) and ev[2].v == pytest.approx(-1.2 * T.KNOT)
    assert any("slack(s) inserted" in str(x.message) for x in w)
    # opposite maxima without slack: a zero is inserted where the straight join crosses 0
    tz = T.parse_utc("2021-01-01T03:00:00Z") + 3 * 3600 * 1.0 / 2.2
    assert tide.speed_major(tz) == pytest.approx(0.0, abs=1e-12)

    cases = {
        "Date_Time (GMT), Event\n2021-01-01 00:00, slack\n": (1, "lacks column"),
        "Date_Time (GMT), Event, Speed (cm/sec)\n2021-01-01 00:00, slack,-\n"
        "2021-01-01 3:xx, flood,40\n": (3, "bad time"),
        "Date_Time (GMT), Event, Speed (cm/sec)\n2021-01-01 00:00, slack,-\n"
        "2021-01-01 03:00, high,40\n": (3, "unknown event"),
        "Date_Time (GMT), Event, Speed (cm/sec)\n2021-01-01 03:00, slack,-\n"
        "2021-01-01 02:00, flood,40\n": (3, "not increasing"),
        "Date_Time (GMT), Event, Speed (cm/sec)\n2021-01-01 03:00, flood,abc\n": (2, "bad speed"),
        "Date_Time (LST/LDT), Event, Speed (cm/sec)\n2021-01-01 03:00, flood,40\n": (1, "local"),
        "Time, Type, Velocity_Major\n2021-01-01 03:00, flood,40\n": (1, "name its units"),
    }
    for k, (text, (line, msg)) in enumerate(cases.items()):
        p = _write(tmp_path, text, f"bad{k}.csv")
        with pytest.raises(InputError, match=msg) as e:
            T.read_event_table(p)
        assert e.value.file == str(p) and e.value.line == line, text

    sign = _write(tmp_path, "Date_Time (GMT), Event, Speed (cm/sec)\n2021-01-01 00:00, slack,-\n"
                            "2021-01-01 03:00, flood,-40\n", "sign.csv")
    with pytest.warns(UserWarning, match="disagree in sign"):
        ev = T.read_event_table(sign)
    assert ev[1].v == pytest.approx(0.40)
    # read again (the parse is kept): the same events and the same warning
    with pytest.warns(UserWarning, match="disagree in sign"):
        again = T.read_event_table(sign)
    assert [(e.t, e.kind, e.v, e.line) for e in again] == [(e.t, e.kind, e.v, e.line) for e in ev]
    # a file rewritten under the same name is read anew
    _write(tmp_path, "Date_Time (GMT), Event, Speed (cm/sec)\n2021-01-01 00:00, slack,-\n"
                     "2021-01-01 03:00, flood,50\n", "sign.csv")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert T.read_event_table(sign)[1].v == pytest.approx(0.50)


def test_normalised_event_table(tmp_path):
    p = _write(tmp_path, "time_utc,kind,velocity_major_mps,flood_toward_deg,ebb_toward_deg,"
                         "bin_depth_m\n2021-01-01T00:00:00Z,slack,,255,69,5\n"
                         "2021-01-01T03:00:00Z,flood,0.5,255,69,5\n"
                         "2021-01-01T06:10:00Z,slack,,255,69,5\n", "norm.csv")
    ev = T.read_event_table(p)
    assert [e.kind for e in ev] == ["slack", "flood", "slack"]
    assert ev[1].v == 0.5 and ev[2].t - ev[0].t == 6 * 3600 + 600


def _field(table, **layer):
    from augdrake.environment.currents import CurrentConfig, LayerConfig, make_current_source
    from augdrake.geo import LocalFrame
    cfg = CurrentConfig(layers=[LayerConfig(type="tide_events", file=table, name="act",
                                            flood_toward_deg=255.0, ebb_toward_deg=69.0,
                                            **layer)])
    return make_current_source(cfg, LocalFrame(41.5, -70.7), "2021-04-10T00:00:00Z")


def test_a_run_outside_the_table_is_an_error_before_it_starts(table):
    from augdrake.environment.currents import check_time_coverage
    f = _field(table)
    last = T.parse_utc("2022-12-31T23:56:00Z")          # the table's last event
    check_time_coverage(f, last - 86400.0, 86400.0)      # ends on it: covered
    with pytest.raises(InputError, match="ends after the data of current layer 'act'") as e:
        check_time_coverage(f, last - 86400.0, 86401.0)
    assert e.value.field == "duration_s"
    assert "2020-01-01T03:29:00Z .. 2022-12-31T23:56:00Z" in e.value.message
    assert str(table) in e.value.message and "extrapolate: zero" in e.value.message
    first = T.parse_utc("2020-01-01T03:29:00Z")
    with pytest.raises(InputError, match="starts before") as e:
        check_time_coverage(f, first - 60.0, 3600.0)
    assert e.value.field == "start_utc"
    with pytest.raises(InputError, match="lies outside") as e:
        check_time_coverage(f, T.parse_utc("2030-01-01T00:00:00Z"), 60.0)
    assert e.value.field == "start_utc"
    # The layer switched off (from 1 h before the table ends, scenario time) is never asked.
    epoch = last - 86400.0
    f.set_gain("act", 82800.0, 0.0)
    check_time_coverage(f, epoch, 2 * 86400.0)
    f.set_gain("act", 86400.0 + 600.0, 1.0)              # back on after the end: asked again
    with pytest.raises(InputError, match="ends after"):
        check_time_coverage(f, epoch, 2 * 86400.0)
    # A table that extrapolates with zero answers for any time.
    check_time_coverage(_field(table, extrapolate="zero"), T.parse_utc("2030-01-01T00:00:00Z"),
                        86400.0)


def _cut(table, tmp_path, days: float, at_line: int = 2000):
    """The real table without the events of ``days`` days after line ``at_line``."""
    rows = table.read_text().splitlines(keepends=True)
    t0 = T.read_event_table(table)[at_line - 2].t
    keep = rows[:at_line]
    keep += [r for r in rows[at_line:]
             if T._gmt_minutes(r.split(",")[0].strip()) > t0 + days * 86400.0]
    out = tmp_path / "gap.csv"
    out.write_text("".join(keep))
    return out, t0


def test_a_gap_in_the_table_is_never_interpolated_across(table, tmp_path):
    from augdrake.environment.currents import check_time_coverage
    cut, t0 = _cut(table, tmp_path, 20.0)
    ev = T.read_event_table(cut)
    tide = T.EventTide(ev, source=str(cut))
    assert [round((b - a) / 86400.0) for a, b in tide.gaps_unix()] == [20]
    (a, b), = tide.gaps_unix()
    with pytest.raises(InputError, match=r"falls in a 20\.\d-day gap of the event table") as e:
        tide.speed_major(a + 86400.0)
    assert e.value.file == str(cut) and e.value.line == 2001   # the first event after the hole
    assert tide.speed_major(a - 3600.0) == pytest.approx(T.EventTide(
        T.read_event_table(table)).speed_major(a - 3600.0))     # before it: the real tide
    f = _field(cut)
    check_time_coverage(f, a - 86400.0, 86400.0 - 1.0)          # ends before the hole
    with pytest.raises(InputError, match=r"crosses a 20\.\d-day gap in the data of current "
                                         r"layer 'act'") as e:
        check_time_coverage(f, a - 86400.0, 2 * 86400.0)
    assert e.value.field == "start_utc"


@pytest.mark.parametrize("speed,unit", [("-inf", "cm/sec"), ("nan", "cm/sec"),
                                        ("1e9", "cm/sec"), ("43", "knots")])
def test_impossible_event_speeds_are_errors_at_their_line(tmp_path, speed, unit):
    p = tmp_path / "bad.csv"
    p.write_text(f"Date_Time (GMT), Event, Speed ({unit})\n2021-04-10 14:27, ebb, -0.29\n"
                 f"2021-04-10 15:56, slack, -\n2021-04-10 18:40, flood, {speed}\n")
    with pytest.raises(InputError, match="is not a tidal current") as e:
        T.read_event_table(p)
    assert (e.value.file, e.value.line) == (str(p), 4)
