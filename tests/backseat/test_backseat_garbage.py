"""A raw client on the real pty/TCP link: every kind of garbage is answered $ER and logged, the
simulation never stops, good sentences around the garbage are applied at the next cycle, and
a client that disconnects and reconnects gets every value again, without a second $HI (one per
link-up, as on the glider's UART)."""

import base64
import os
import select
import socket
import sys
import threading
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from bsd_sim import INI, Recorder, build_sim, finish  # noqa: E402

from augdrake.backseat import attach_backseat  # noqa: E402
from augdrake.slocum.extctl import frame  # noqa: E402


class Client:
    """Test side of the link: raw bytes in and out, lines with a deadline."""

    def __init__(self, opener):
        self.opener = opener
        self.fd = self.sock = None
        self.buf = b""
        self.received = []

    def open(self):
        r = self.opener()
        if isinstance(r, socket.socket):
            self.sock = r
            self.sock.setblocking(False)
        else:
            self.fd = r
        self.buf = b""

    def fileno(self):
        return self.sock.fileno() if self.sock else self.fd

    def close(self):
        if self.sock:
            self.sock.close()
            self.sock = None
        elif self.fd is not None:
            os.close(self.fd)
            self.fd = None

    def send(self, data: bytes):
        if self.sock:
            self.sock.sendall(data)
        else:
            os.write(self.fd, data)

    def line(self, timeout=10.0) -> str:
        end = time.monotonic() + timeout
        while b"\n" not in self.buf:
            left = end - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no line; have {self.buf!r}")
            r, _, _ = select.select([self.fileno()], [], [], left)
            if r:
                data = self.sock.recv(4096) if self.sock else os.read(self.fd, 4096)
                if not data:
                    raise ConnectionError("closed")
                self.buf += data
        raw, _, self.buf = self.buf.partition(b"\n")
        text = raw.decode("latin-1").strip()
        self.received.append(text)
        return text

    def until_sd(self) -> list[str]:
        """Lines up to and including the next $SD (the next cycle)."""
        got = []
        while True:
            ln = self.line()
            got.append(ln)
            if ln.startswith("$SD"):
                return got

    def exchange(self, data: bytes) -> list[str]:
        """Send in reply to a cycle; the glider's replies come before the next $SD."""
        self.send(data)
        return self.until_sd()[:-1]


def bad_checksum(body):
    good = frame(body)
    return good[:-4] + (b"00" if good[-4:-2] != b"00" else b"11") + b"\r\n"


def run_session(client: Client, script, results, errors):
    try:
        client.open()
        hello = client.until_sd()
        results["hello"] = hello
        script(client, results)
    except Exception as e:  # reported by the test thread
        errors.append(e)
    finally:
        client.close()


def start(tmp_path, transport, script, **kw):
    sim, mh = build_sim(tmp_path)
    rec = Recorder()
    ep = attach_backseat(sim, mh, "glider1", transport, lockstep=True, timeout_s=2.0,
                         connect_timeout_s=10.0, max_missed=2, **kw)
    mh.vehicles["glider1"].controller.add_cycle_hook(rec)
    if transport == "pty":
        def opener():
            return os.open(ep.address, os.O_RDWR | os.O_NOCTTY)
    else:
        host, port = ep.address.split(":")

        def opener():
            return socket.create_connection((host, int(port)), timeout=5)
    client = Client(opener)
    results, errors = {}, []
    th = threading.Thread(target=run_session, args=(client, script, results, errors),
                          daemon=True)
    th.start()
    return sim, mh, ep, rec, client, th, results, errors


def garbage_script(c: Client, res):
    c.exchange(frame("SW,4:1"))                                     # a good heartbeat
    res["bad_checksum"] = c.exchange(bad_checksum("SW,0:9.5"))
    res["truncated"] = c.exchange(b"$SW,0:9.\r\n")
    res["unknown"] = c.exchange(frame("XY,1,2"))
    res["noise"] = c.exchange(bytes(range(256)) * 3 + b"\n")
    res["is_index"] = c.exchange(frame("SW,7:3.0,99:1"))
    res["good"] = c.exchange(frame("SW,0:7.5") + frame("MD,3,1"))
    # noise in front of a good sentence: retried from its '$'
    res["prefixed"] = c.exchange(b"\x07\xffboot$" + frame("SW,1:3"))
    # file read: $FI chunks, each acknowledged with $GO, then a bare $FI
    c.send(frame("FR,extctl.ini"))
    data = b""
    while True:
        ln = c.line()
        if ln.startswith("$FI,"):
            data += base64.b64decode(ln[4:ln.rfind("*")])
            c.send(frame("GO"))
        elif ln.startswith("$FI*"):
            break
    res["file"] = data
    c.until_sd()
    res["missing"] = c.exchange(frame("FR,nothere.txt"))
    res["write"] = c.exchange(frame("FW,note.txt") + frame("FO," + base64.b64encode(
        b"hello from the backseat\n").decode()) + frame("FC"))
    res["corrupt_chunk"] = c.exchange(frame("FW,bad.txt") + frame("FO,###") + frame("FC"))
    res["ls"] = c.exchange(frame("LS,missions,*.mi"))
    res["txt"] = c.exchange(frame("TXT,hello glider"))
    # unplug, plug back in: the glider sends everything again (no $HI: the proglet runs on)
    c.close()
    time.sleep(0.05)
    c.open()
    res["rehello"] = c.until_sd()
    c.exchange(frame("SW,0:8"))
    c.exchange(frame("SW,4:2"))


def test_garbage_is_answered_and_the_mission_goes_on(tmp_path):
    sim, mh, ep, rec, client, th, res, errors = start(tmp_path, "pty", garbage_script)
    finish(sim, mh, ep, th, 120.0)
    assert not errors, errors
    t_end = sim.get_context().get_time()
    assert t_end == pytest.approx(120.0)
    eng = mh.vehicles["glider1"].controller.engine(
        mh.vehicles["glider1"].controller.GetMyContextFromRoot(sim.get_context()))
    assert eng.running and eng.result is None
    assert res["hello"][0] == "$HI*01" and res["hello"][-1].startswith("$SD")

    def er(lines, text):
        return [ln for ln in lines if ln.startswith("$ER") and text in ln]
    assert er(res["bad_checksum"], "bad checksum")
    assert er(res["truncated"], "no checksum")
    assert er(res["unknown"], "unknown sentence,XY")
    assert er(res["noise"], "")
    assert er(res["is_index"], "index not writable,7 m_depth")
    assert er(res["is_index"], "unknown index,99")
    assert res["good"] == [] and res["prefixed"] == []
    assert res["file"] == INI.read_bytes()
    assert er(res["missing"], "file not found,nothere.txt")
    assert "$FI*0F" in res["missing"]
    assert frame("NEXT").decode().strip() in res["write"]
    assert (tmp_path / "glider1" / "science" / "logs" / "note.txt").read_bytes() == \
        b"hello from the backseat\n"
    assert er(res["corrupt_chunk"], "bad base64")
    assert not (tmp_path / "glider1" / "science" / "logs" / "bad.txt").exists()
    size = (INI.parents[2] / "missions" / "bsd_yo.mi").stat().st_size
    assert any(ln.startswith(f"$LS,missions,bsd_yo.mi:{size}*") for ln in res["ls"])
    assert any(ln.startswith("$LS,missions*") for ln in res["ls"])
    assert any("BSD says: hello glider" in text for _, _, text in ep.stats.events)
    assert res["rehello"][0].startswith("$SD") and "$HI*01" not in res["rehello"]
    sd = ",".join(ln.split("*")[0] for ln in res["rehello"] if ln.startswith("$SD"))
    assert all(f",{i}:" in sd for i in range(6, 14))            # every `is` index again
    # the unplug, and the client leaving at the end of its script
    assert ep.stats.disconnects == 2 and ep.stats.connects == 2
    # good values were applied at the cycle after they arrived, garbage never was
    a = [v for _, v in rec.series("u_mission_param_a")]
    assert 9.5 not in a and 9.0 not in a
    assert a.index(7.5) < a.index(8.0) and a[-1] == 8.0
    assert rec.series("u_mission_param_b")[-1][1] == 3.0
    assert rec.series("u_mission_mode")[-1][1] == 1.0             # $MD,3,1 on 0
    assert rec.series("sci_generic_a")[-1][1] == 2.0
    # each rejection is in the mission's own log
    log = (tmp_path / "glider1" / "bsd_yo.log").read_text()
    for text in ("rejected: bad checksum", "rejected: no checksum", "rejected: unknown sentence",
                 "rejected: not a sentence", "backseat disconnected",
                 "backseat reconnected"):
        assert text in log, text
    assert "rejected: bad checksum" in (tmp_path / "glider1" / "extctl.log").read_text()
    # one timeout around the unplug, max_missed after the client left: then free-running
    assert ep.stats.timeouts <= 3
    assert any("lockstep suspended" in text for _, _, text in ep.stats.events)


def test_tcp_client_replaced_by_a_new_one(tmp_path):
    """TCP: a second client takes the link over (like moving the cable); it gets every value
    (no second $HI) and its writes count, the first one's connection is closed."""
    def script(c: Client, res):
        c.exchange(frame("SW,0:6.5"))
        c.exchange(frame("SW,4:1"))
        second = Client(c.opener)
        second.open()
        res["second_hello"] = second.until_sd()
        second.exchange(frame("SW,0:9"))
        second.exchange(frame("SW,4:2"))
        try:
            c.line(timeout=2.0)
            res["first_closed"] = False
        except (ConnectionError, OSError):
            res["first_closed"] = True
        second.close()

    sim, mh, ep, rec, client, th, res, errors = start(tmp_path, "tcp", script)
    finish(sim, mh, ep, th, 60.0)
    assert not errors, errors
    assert res["second_hello"][0].startswith("$SD") and "$HI*01" not in res["second_hello"]
    sd = ",".join(ln.split("*")[0] for ln in res["second_hello"])
    assert all(f",{i}:" in sd for i in range(6, 14))            # every `is` index
    assert res["first_closed"]
    a = [v for _, v in rec.series("u_mission_param_a")]
    assert 6.5 in a and a.index(6.5) < a.index(9.0)
    assert sim.get_context().get_time() == pytest.approx(60.0)


def test_silent_backseat_costs_max_missed_timeouts_then_free_runs(tmp_path):
    """Nobody ever connects: the first cycle waits connect_timeout_s, then max_missed
    timeouts, then the simulation runs free (and finishes)."""
    sim, mh = build_sim(tmp_path)
    ep = attach_backseat(sim, mh, "glider1", "tcp", lockstep=True, timeout_s=0.2,
                         connect_timeout_s=0.2, max_missed=2)
    try:
        sim.Initialize()
        sim.AdvanceTo(200.0)
    finally:
        ep.close()
    assert sim.get_context().get_time() == pytest.approx(200.0)
    assert ep.stats.timeouts == 2 and ep.stats.connects == 0
    # Free-running after the second miss: of the 50 cycles it served (t = 0 .. 196 s) only those
    # two waited for the backseat (a count, not a wall time: the machine's load cannot change it).
    assert ep.stats.waits == 2 and ep.stats.cycles == 50
    assert any("lockstep suspended" in text for _, _, text in ep.stats.events)


class ProgletSwitch:
    """Cycle hook: the mission switches the extctl proglet off (c_extctl_on -1) at 20 s and on
    again at 40 s; while it is off it waits until the client has sent something."""

    def __init__(self, sent: threading.Event):
        self.sent = sent

    def before_cycle(self, eng, t):
        if t == 20.0:
            eng.put("c_extctl_on", -1.0)
        elif t == 40.0:
            eng.put("c_extctl_on", 0.0)

    def after_cycle(self, eng, t):
        if t == 24.0:
            self.sent.wait(timeout=5.0)
            time.sleep(0.05)                 # let the bytes reach the glider's UART


def test_link_follows_the_start_sensor(tmp_path):
    """$BY when the proglet stops, bytes sent meanwhile are lost, $HI when it restarts."""
    sent = threading.Event()

    def script(c: Client, res):
        c.exchange(frame("SW,0:6"))
        while not c.line().startswith("$BY"):
            pass
        c.send(frame("SW,0:9"))             # nobody listens
        sent.set()
        while not c.line().startswith("$HI"):
            pass
        c.until_sd()
        c.exchange(frame("SW,0:7"))

    sim, mh = build_sim(tmp_path)
    rec = Recorder()
    ctrl = mh.vehicles["glider1"].controller
    ctrl.add_cycle_hook(ProgletSwitch(sent))
    ep = attach_backseat(sim, mh, "glider1", "tcp", lockstep=True, timeout_s=1.0,
                         connect_timeout_s=10.0, max_missed=1)
    ctrl.add_cycle_hook(rec)
    host, port = ep.address.split(":")
    client = Client(lambda: socket.create_connection((host, int(port)), timeout=5))
    res, errors = {}, []
    th = threading.Thread(target=run_session, args=(client, script, res, errors), daemon=True)
    th.start()
    finish(sim, mh, ep, th, 80.0)
    assert not errors, errors
    a = [v for _, v in rec.series("u_mission_param_a")]
    assert 6.0 in a and 7.0 in a and 9.0 not in a
    assert [text for _, _, text in ep.stats.events if text.startswith("link")] == \
        ["link up: $HI", "link down: $BY", "link down: 12 bytes dropped", "link up: $HI",
         "link down: $BY"]                                    # the last one: close()


def test_free_running_paced_link(tmp_path):
    """Without lockstep the simulator never waits: paced at 50x, the client's writes (sent
    whenever it likes) reach the mission at the cycle after they arrive."""
    sim, mh = build_sim(tmp_path)
    rec = Recorder()
    ep = attach_backseat(sim, mh, "glider1", "tcp", lockstep=False, realtime_factor=50.0)
    mh.vehicles["glider1"].controller.add_cycle_hook(rec)
    host, port = ep.address.split(":")
    sock = socket.create_connection((host, int(port)), timeout=5)
    try:
        sim.Initialize()
        sim.AdvanceTo(8.0)                       # the link comes up in the first cycle
        assert ep.stats.connects == 1
        sock.sendall(frame("SW,0:5.5"))
        time.sleep(0.05)
        sim.AdvanceTo(40.0)
    finally:
        sock.close()
        ep.close()
    # paced by Drake's Simulator at the asked rate (its pacing is Drake's, tested there); the
    # link itself never held a cycle
    assert sim.get_target_realtime_rate() == 50.0
    assert ep.stats.waits == 0 and ep.stats.timeouts == 0
    a = rec.series("u_mission_param_a")
    assert a[0][1] == 11.0 and a[-1][1] == 5.5
    t_applied = next(t for t, v in a if v == 5.5)
    assert t_applied == pytest.approx(8.0, abs=4.01)   # the next cycle after it arrived


def test_hi_once_per_link_up_for_a_client_reading_one_line_per_run(tmp_path):
    """A cron-style client opens the pty, reads one line and closes, three times: the first
    run sees $HI, the others see $SD (before, every open got $HI, so it never saw data)."""
    def script(c: Client, res):
        res["runs"] = [res["hello"][0]]
        c.close()
        for _ in range(2):
            time.sleep(0.05)
            c.open()
            res["runs"].append(c.line())
            c.close()
        c.open()
        c.until_sd()
        c.exchange(frame("SW,0:6.5"))

    # Paced (20x: 3 s of wall for the 60 s run): with no client on the link lockstep has
    # nothing to wait for, and the unpaced run could end (closing the pty) between two of the
    # client's opens.
    sim, mh, ep, rec, client, th, res, errors = start(tmp_path, "pty", script,
                                                      realtime_factor=20.0)
    finish(sim, mh, ep, th, 60.0)
    assert not errors, errors
    first, *later = res["runs"]
    assert first == "$HI*01"
    assert len(later) == 2 and all(ln.startswith("$SD,") for ln in later)
    assert [t for _, _, t in ep.stats.events].count("link up: $HI") == 1
    assert 6.5 in [v for _, v in rec.series("u_mission_param_a")]
