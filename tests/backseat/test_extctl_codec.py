"""extctl sentence codec, extctl.ini index map and the glider-side session, without a link."""

import base64

import pytest

from augdrake.errors import InputError
from augdrake.slocum.extctl import (ExtctlSession, Invalid, LineDecoder, ModeBits, Sentence,
                                    Write, checksum, frame, parse_extctl_ini, parse_line)

SPEC_INI = """# extctl.ini - invented example for the augdrake tests
mp
u_mission_param_a            # 0  desired heading (rad)
u_mission_param_b            # 1  dive depth (m)
os
sci_generic_a nodim          # 2  status word from the BSD
sci_wants_surface enum       # 3
is
m_present_time timestamp     # 4
m_depth m                    # 5
m_heading rad                # 6
m_water_vx m/s               # 7
m_water_vy m/s               # 8
m_lat lat                    # 9
m_lon lon                    # 10
baud
9600
packet_size
600
"""


@pytest.mark.parametrize("text,body", [
    ("$HI*01", "HI"), ("$FI*0F", "FI"), ("$SW,0:1.570796*37", "SW,0:1.570796"),
    ("$MD,5,1*0D", "MD,5,1"), ("$LS,logs,*.dat*7D", "LS,logs,*.dat"),
    ("$SW,0:1.570796,1:60.000000*38", "SW,0:1.570796,1:60.000000"),
    ("$MD,2,2*09", "MD,2,2"), ("$MD,1,1*09", "MD,1,1")])
def test_spec_worked_examples_round_trip(text, body):
    assert frame(body) == (text + "\r\n").encode()
    s = parse_line(text + "\r\n")
    assert isinstance(s, Sentence) and s.body == body


def test_checksum_is_xor_and_lower_case_hex_is_accepted():
    assert checksum("HI") == ord("H") ^ ord("I")
    assert isinstance(parse_line("$sW,0:1.570796*37"), Invalid)     # the body is checksummed
    assert parse_line(frame("sw,1:2").decode()).kind == "SW"           # the type is not case-bound
    s = parse_line("$SD,4:1767225600,5:12.625*" + f"{checksum('SD,4:1767225600,5:12.625'):02x}")
    assert isinstance(s, Sentence) and s.kind == "SD"
    assert s.fields == ("4:1767225600", "5:12.625")


@pytest.mark.parametrize("line,reason", [
    ("$SW,0:1.5*00", "bad checksum"), ("$SW,0:1.5", "no checksum"), ("SW,0:1*37", "not a"),
    ("$SW,0:1*3", "malformed checksum"), ("$\x01\x02*03", "non-printable"), ("", "not a")])
def test_invalid_lines_say_why(line, reason):
    r = parse_line(line)
    assert isinstance(r, Invalid) and reason in r.reason


def test_retry_from_the_last_dollar():
    # boot noise, and a partial sentence in front of a good one
    assert parse_line("\x00garbage$HI*01").body == "HI"
    assert parse_line("$SW,0:1.5$MD,5,1*0D").body == "MD,5,1"


def test_line_decoder_strips_nul_and_cuts_binary_noise():
    d = LineDecoder(max_line=50)
    assert d.feed(b"$HI*01\r") == ["$HI*01"]
    assert d.feed(b"\n$FI") == []
    assert d.feed(b"*0F\x00\r\n") == ["$FI*0F"]
    noise = d.feed(bytes(range(14, 200)))           # no line end: not buffered forever
    assert len(noise) == 1 and d.pending == 0


def test_ini_indices_run_on_across_sections_and_options():
    ini = parse_extctl_ini(SPEC_INI, "extctl.ini")
    assert [e.index for e in ini.entries] == list(range(11))
    assert ini.index("m_depth") == 5 and ini.by_index[3].name == "sci_wants_surface"
    assert [e.section for e in ini.entries[:4]] == ["mp", "mp", "os", "os"]
    assert ini.baud == 9600 and ini.packet_size == 600
    assert ini.by_index[0].units == "X" and ini.by_index[0].kind == "float64"
    assert ini.by_index[3].kind == "int8" and ini.by_index[5].kind == "float32"
    one_line = parse_extctl_ini("os\nsci_generic_a nodim\nbaud 19200\n", profile="twr-10.5")
    assert one_line.baud == 19200


@pytest.mark.parametrize("text,line,what", [
    ("mp\nu_mission_param_a\nbogus_entry\nis\nm_depth\n", 5, "units missing"),
    ("m_depth m\n", 1, "before any"),
    ("is\nm_depth m\nm_depth m\n", 3, "listed twice"),
    ("is\nm_depth m extra\n", 2, "expected 'name units'"),
    ("packet_size\nlots\n", 2, "integer"),
])
def test_ini_errors_name_the_line(text, line, what):
    with pytest.raises(InputError) as e:
        parse_extctl_ini(text, "x/extctl.ini")
    assert e.value.line == line and what in e.value.message and e.value.file == "x/extctl.ini"


def test_old_firmware_ini_rules():
    with pytest.raises(InputError, match="mp section needs profile bsd"):
        parse_extctl_ini(SPEC_INI, profile="twr-10.5")
    with pytest.raises(InputError, match="must start with the os section"):
        parse_extctl_ini("is\nm_depth m\n", profile="twr-10.5")
    many = "os\n" + "".join(f"sci_generic_{i} nodim\n" for i in range(33))
    with pytest.raises(InputError, match="at most 32"):
        parse_extctl_ini(many, profile="twr-10.5")
    assert len(parse_extctl_ini(many, profile="bsd").entries) == 33


def test_value_formatting_rules():
    ini = parse_extctl_ini(SPEC_INI)
    assert ini.by_index[4].format(1767225600.123456789) == "1767225600.12346"   # 15 digits
    assert ini.by_index[5].format(12.62512345678) == "12.62512"                  # 7 digits
    assert ini.by_index[3].format(1.0) == "1"
    assert ini.by_index[9].format(4133.3483) == "4133.3483"


def session(**kw):
    log = []
    s = ExtctlSession(parse_extctl_ini(SPEC_INI), on_log=lambda lv, t: log.append((lv, t)),
                      **kw)
    return s, log


def out_lines(s):
    return s.take_output().decode().split("\r\n")[:-1]


def test_sd_sends_changed_values_packed_into_packet_size():
    s, _ = session()
    vals = dict(m_present_time=1767225600.0, m_depth=12.625, m_heading=1.0, m_water_vx=0.1,
                m_water_vy=-0.2, m_lat=4133.3483, m_lon=-7041.6877)
    s.hello(vals)
    lines = out_lines(s)
    assert lines[0] == "$HI*01" and lines[1].startswith("$SD,4:1767225600,5:12.625,6:1,")
    vals["m_depth"] = 13.0
    vals["m_present_time"] += 4
    assert s.sd(vals) == 2
    assert out_lines(s) == [frame("SD,4:1767225604,5:13").decode().strip()]
    assert s.sd(vals) == 0 and out_lines(s) == []
    s.ini.packet_size = 30
    assert s.sd(vals, full=True) == 7
    lines = out_lines(s)
    assert len(lines) > 2 and all(len(ln) + 2 <= 30 for ln in lines)
    got = ",".join(ln.split("*")[0][4:] for ln in lines)
    assert got.split(",") == [f"{i}:{t}" for i, t in zip(
        range(4, 11), ("1767225604", "13", "1", "0.1", "-0.2", "4133.3483", "-7041.6877"))]


def test_sw_writes_queue_for_the_next_cycle_and_bad_pairs_are_answered():
    s, log = session()
    s.feed(frame("SW,0:1.570796,1:60.000000") + frame("SW,3:1.4,5:2,12:1,x:y,2:nan"))
    pending = s.take_pending()
    assert pending == [Write("u_mission_param_a", 1.570796), Write("u_mission_param_b", 60.0),
                       Write("sci_wants_surface", 1.0)]            # enum: int8
    errs = [ln for ln in out_lines(s) if ln.startswith("$ER")]
    assert [e.split("*")[0] for e in errs] == [
        "$ER,index not writable,5 m_depth", "$ER,unknown index,12", "$ER,bad SW pair,x:y",
        "$ER,bad SW pair,2:nan"]
    assert s.stats["rejected"] == 4
    # the 16 s re-send repeats a value: applied again, but logged only at debug level
    s.feed(frame("SW,0:1.570796"))
    assert s.take_pending() == [Write("u_mission_param_a", 1.570796)]
    assert log[-1][0] == "debug"


def test_md_mask_arithmetic():
    s, _ = session()
    s.feed(frame("MD,5,1") + frame("MD,2,2") + frame("MD,1,0") + frame("MD,-1,0"))
    ops = s.take_pending()
    assert ops == [ModeBits(5, 1), ModeBits(2, 2), ModeBits(1, 0)]
    mode = 0b1100
    for op in ops:
        mode = op.apply(mode)
    # 1100 -> (1100 & ~0101) | 0001 = 1001 -> | 0010 = 1011 -> clear bit 0 = 1010
    assert mode == 0b1010
    assert any("bad MD" in ln for ln in out_lines(s))


def test_unknown_and_glider_side_sentences_are_rejected():
    s, _ = session()
    s.feed(frame("SD,4:1") + frame("QQ") + b"$HI*02\r\n")
    errs = [ln.split("*")[0] for ln in out_lines(s)]
    assert errs == ["$ER,unknown sentence,SD", "$ER,unknown sentence,QQ",
                    "$ER,bad checksum 02 (expected 01),?HI?02"]
    old, _ = session(profile="twr-10.5")
    old.feed(frame("GO") + frame("QQ"))
    assert out_lines(old) == [] and old.stats["rejected"] == 2      # old firmware: log only


def test_file_read_with_go_handshake_and_a_missing_file(tmp_path):
    card = tmp_path / "card"
    (card / "science" / "config").mkdir(parents=True)
    data = bytes(range(256)) * 3
    (card / "science" / "config" / "PROG.DAT").write_bytes(data)
    s, _ = session(card_root=card)
    s.feed(frame("FR,prog.dat"))                    # 8.3 names: any case
    got = b""
    for _ in range(10):
        lines = out_lines(s)
        assert len(lines) == 1
        if lines[0] == "$FI*0F":
            break
        got += base64.b64decode(lines[0][4:lines[0].rfind("*")])
        s.feed(frame("GO"))
    assert got == data
    s.feed(frame("GO"))
    assert out_lines(s)[0].startswith("$ER,GO without a file transfer")
    s.feed(frame("FR,../card/science/config/prog.dat") + frame("FR,nothere"))
    lines = [ln.split("*")[0] for ln in out_lines(s)]
    assert lines == ["$ER,file not found,../card/science/config/prog.dat", "$FI",
                     "$ER,file not found,nothere", "$FI"]


def test_file_write_with_a_corrupted_chunk_restarts(tmp_path):
    s, log = session(write_root=tmp_path)
    chunk = base64.b64encode(b"abc").decode()
    s.feed(frame("FW,a.txt") + frame("FO," + chunk) + b"$FO,YWJj*00\r\n" + frame("FC"))
    lines = [ln.split("*")[0] for ln in out_lines(s)]
    assert lines[0] == "$NEXT" and lines[1].startswith("$ER,bad checksum")
    assert lines[2] == "$ER,FC without FW"
    assert not (tmp_path / "logs" / "a.txt").exists()
    s.feed(frame("FW,a.txt") + frame("FO," + chunk) + frame("FO," + chunk) + frame("FC"))
    assert (tmp_path / "logs" / "a.txt").read_bytes() == b"abcabc"
    s.feed(frame("FW,../../etc/x"))
    assert out_lines(s)[-1].startswith("$ER,bad file name")
    nowrite, _ = session()
    nowrite.feed(frame("FW,a.txt"))
    assert out_lines(nowrite)[0].startswith("$ER,no writable card")
