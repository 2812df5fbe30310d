"""A backseat card laid out as on the glider (flight/ and science/ side by side), started the
way backseat cards start it (c_science_all_on, the start sensor of proglets.dat), old-firmware
file reads ($FR answered at once, no $GO), and the extctl.ini location options."""

import base64
import os
import select
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from bsd_sim import Recorder, finish  # noqa: E402

from augdrake.backseat import attach_backseat  # noqa: E402
from augdrake.errors import InputError  # noqa: E402
from augdrake.slocum.extctl import (find_extctl_ini, frame, proglet_start_sensor,  # noqa: E402
                                    science_config_dirs)

OLD_INI = """# old-firmware map: os first, no mp
os
sci_generic_a nodim          # 0
sci_wants_surface enum       # 1
is
m_present_time timestamp     # 2
m_depth m                    # 3
"""

MISSION = """behavior: abend
    b_arg: overtime(s)        -1
behavior: set_heading
    b_arg: use_heading(enum)   1
    b_arg: heading_value(X)    0
behavior: yo
    b_arg: start_when(enum)    0
    b_arg: d_target_depth(m)  15
    b_arg: c_target_depth(m)   4
    b_arg: num_half_cycles_to_do(nodim) -1
    b_arg: end_action(enum)    2
behavior: sensors_in
{start}
"""


def glider_card(tmp_path, start_line, proglets=None):
    """tmp/card/flight/{missions,mafiles} and tmp/card/science/config/extctl.ini."""
    flight = tmp_path / "card" / "flight"
    for d in ("missions", "mafiles"):
        (flight / d).mkdir(parents=True)
    (flight / "missions" / "bsd.mi").write_text(MISSION.format(start=start_line))
    sci = tmp_path / "card" / "Science" / "CONFIG"          # any case, as on the card
    sci.mkdir(parents=True)
    (sci / "EXTCTL.INI").write_text(OLD_INI)
    if proglets is not None:
        (sci / "proglets.dat").write_text(proglets)
    scn = tmp_path / "scn.yaml"
    scn.write_text(textwrap.dedent(f"""\
        name: card_test
        origin: {{lat_deg: 54.75, lon_deg: 15.10}}
        start_utc: "2016-06-23T17:51:00Z"
        duration_s: 120
        vehicles:
          - name: glider1
            vehicle: comet
            mission:
              slocum: {{file: {flight / 'missions' / 'bsd.mi'}, profile: twr-10.5}}
        environment: {{water_density_kg_m3: 1004.0}}
        """))
    return scn


def build(scn, log_dir):
    from augdrake.diagrams.mission import build_mission_diagram
    from augdrake.scenario import load_scenario
    from augdrake.simconfig import make_simulator, simulator_config_from_dict
    s = load_scenario(scn)
    diagram, mh = build_mission_diagram(s, log_dir=Path(log_dir))
    sim = make_simulator(diagram, simulator_config_from_dict(s.simulator))
    mh.install(sim)
    return sim, mh


def fly_with_pty_client(sim, mh, ep, talk, t_end=60.0):
    """Run the simulation while ``talk(fd, got)`` speaks on the link's pty in a thread;
    returns what it put in ``got``."""
    got, errors = {}, []

    def client():
        try:
            fd = os.open(ep.address, os.O_RDWR | os.O_NOCTTY)
            try:
                talk(fd, got)
            finally:
                os.close(fd)
        except Exception as e:  # reported below
            errors.append(e)

    th = threading.Thread(target=client, daemon=True)
    th.start()
    finish(sim, mh, ep, th, t_end)
    assert not errors, errors
    return got


def lines(fd, deadline):
    buf = b""
    while time.monotonic() < deadline:
        r, _, _ = select.select([fd], [], [], 0.2)
        if r:
            buf += os.read(fd, 4096)
            while b"\n" in buf:
                raw, _, buf = buf.partition(b"\n")
                yield raw.decode("latin-1").strip()


def test_science_all_on_starts_the_link_and_the_old_file_read_needs_no_go(tmp_path):
    """No c_extctl_on anywhere: sensors_in sets c_science_all_on 0 (how backseat cards start
    science; the link stayed down before). The ini is found in science/ beside flight/.
    Profile twr-10.5 (old firmware): $FR gets every $FI chunk and the bare $FI at once, no
    $GO needed; a $SW to an os index reaches the mission at the next cycle."""
    scn = glider_card(tmp_path, "    b_arg: c_science_all_on(sec) 0")
    root = tmp_path / "card" / "flight"
    assert find_extctl_ini(root) == tmp_path / "card" / "Science" / "CONFIG" / "EXTCTL.INI"
    assert science_config_dirs(root) == [tmp_path / "card" / "Science" / "CONFIG"]
    sim, mh = build(scn, tmp_path / "out")
    rec = Recorder()
    ep = attach_backseat(sim, mh, "glider1", "pty", lockstep=True, timeout_s=2.0,
                         connect_timeout_s=10.0)
    mh.vehicles["glider1"].controller.add_cycle_hook(rec)
    def talk(fd, got):
        it = lines(fd, time.monotonic() + 30)
        got["first"] = next(it)
        while not next(it).startswith("$SD"):
            pass
        os.write(fd, frame("FR,extctl.ini"))      # and never a $GO
        data = b""
        for ln in it:
            if ln.startswith("$FI,"):
                data += base64.b64decode(ln[4:ln.rfind("*")])
            elif ln.startswith("$FI*"):
                break
        got["file"] = data
        while not next(it).startswith("$SD"):
            pass
        os.write(fd, frame("SW,0:42"))
        for ln in it:
            if ln.startswith("$SD"):
                break

    got = fly_with_pty_client(sim, mh, ep, talk)
    assert got["first"] == "$HI*01"
    assert got["file"] == OLD_INI.encode()
    assert 42.0 in [v for _, v in rec.series("sci_generic_a")]
    assert ep.start_sensor == "c_extctl_on"
    assert any(t == "link up: $HI" for _, _, t in ep.stats.events)


def test_proglets_dat_names_the_start_sensor(tmp_path):
    dat = tmp_path / "proglets.dat"
    dat.write_text("# science proglets\nproglet = ctd41cp\n  uart = 2\n  start_snsr = "
                   "c_ctd41cp_on(sec)\nproglet = extctl\n  uart = 3\n"
                   "  start_snsr = c_bsd_on(sec)   # our backseat\n")
    assert proglet_start_sensor(dat) == "c_bsd_on"
    dat.write_text("proglet = extctl\n  uart = 3\n")
    assert proglet_start_sensor(dat) == "c_extctl_on"        # the c_<proglet>_on rule
    dat.write_text("proglet = ctd41cp\n")
    with pytest.raises(InputError) as e:
        proglet_start_sensor(dat)
    assert e.value.file == str(dat) and "no 'extctl' proglet" in e.value.one_line()


def test_the_link_follows_the_proglets_dat_start_sensor(tmp_path):
    """proglets.dat says extctl starts on c_bsd_on: the mission's c_bsd_on 0 brings the link
    up, c_extctl_on is not looked at."""
    scn = glider_card(tmp_path, "    b_arg: c_extctl_on(sec) -1\nsensor: c_bsd_on(sec) 0",
                      proglets="proglet = extctl\n  start_snsr = c_bsd_on(sec)\n")
    sim, mh = build(scn, tmp_path / "out")
    ep = attach_backseat(sim, mh, "glider1", "tcp", lockstep=False)
    try:
        sim.Initialize()
        sim.AdvanceTo(12.0)
    finally:
        ep.close()
    assert ep.start_sensor == "c_bsd_on"
    assert any(t.startswith("link up") for _, _, t in ep.stats.events)


def test_extctl_ini_from_the_scenario_or_the_option(tmp_path):
    """A card without an extctl.ini: an error that says where it looked and what to give;
    the scenario's mission.slocum.extctl_ini or attach_backseat(extctl_ini=) (simulate
    --extctl-ini) supplies it; a scenario naming a missing one fails at load."""
    scn = glider_card(tmp_path, "    b_arg: c_science_all_on(sec) 0")
    (tmp_path / "card" / "Science" / "CONFIG" / "EXTCTL.INI").unlink()
    sim, mh = build(scn, tmp_path / "out")
    with pytest.raises(InputError) as e:
        attach_backseat(sim, mh, "glider1", "tcp", lockstep=False)
    assert "give --extctl-ini" in e.value.one_line()
    mine = tmp_path / "my_extctl.ini"
    mine.write_text(OLD_INI)
    ep = attach_backseat(sim, mh, "glider1", "tcp", lockstep=False, extctl_ini=mine)
    assert ep.ini.path == str(mine)
    ep.close()
    text = scn.read_text().replace("profile: twr-10.5}", "profile: twr-10.5, extctl_ini: "
                                   "my_extctl.ini}")
    scn.write_text(text)
    sim, mh = build(scn, tmp_path / "out2")
    ep = attach_backseat(sim, mh, "glider1", "tcp", lockstep=False)
    assert ep.ini.path == str(mine)
    ep.close()
    scn.write_text(text.replace("my_extctl.ini", "nothere.ini"))
    from augdrake.scenario import load_scenario
    with pytest.raises(InputError) as e:
        load_scenario(scn)
    assert e.value.file == str(scn) and "extctl.ini not found" in e.value.one_line()


def test_simulate_cli_passes_extctl_ini():
    import argparse
    from augdrake.cli.simulate import _backseat_options, register
    p = argparse.ArgumentParser()
    register(p.add_subparsers())
    args = p.parse_args(["simulate", "x.yaml", "--backseat", "tcp", "--extctl-ini", "a.ini"])
    assert _backseat_options(args)["extctl_ini"] == "a.ini"


def test_newer_firmware_still_serves_a_bsd_that_never_sends_go(tmp_path):
    """Profile bsd waits for $GO after each $FI chunk; a BSD written for the older exchange
    never sends one: it gets the next chunk at every cycle and so the whole file."""
    from bsd_sim import INI, build_sim
    sim, mh = build_sim(tmp_path)
    ep = attach_backseat(sim, mh, "glider1", "pty", lockstep=True, timeout_s=2.0,
                         connect_timeout_s=10.0)
    def talk(fd, got):
        it = lines(fd, time.monotonic() + 60)
        while not next(it).startswith("$SD"):
            pass
        os.write(fd, frame("FR,extctl.ini"))
        data, chunks_between_sd, n = b"", [], 0
        for ln in it:
            if ln.startswith("$FI,"):
                data += base64.b64decode(ln[4:ln.rfind("*")])
                n += 1
            elif ln.startswith("$FI*"):
                break
            elif ln.startswith("$SD"):
                chunks_between_sd.append(n)
                n = 0
                os.write(fd, frame("SW,4:1"))     # a heartbeat, never a $GO
        got["file"], got["per_cycle"] = data, chunks_between_sd

    got = fly_with_pty_client(sim, mh, ep, talk)
    assert got["file"] == INI.read_bytes()
    n_chunks = -(-len(INI.read_bytes()) // 192)
    # the first chunk answers the $FR at once, then one more per cycle
    assert n_chunks >= 3 and len(got["per_cycle"]) >= n_chunks - 2
    assert max(got["per_cycle"]) <= 2 and sum(got["per_cycle"]) <= n_chunks
