"""Derive augdrake's firmware table from a vendor masterdata file.

    python tools/derive_r105_tables.py MASTERDATA [--out augdrake/slocum/data/twr-10.5.json]

The vendor file is reference material that cannot ship with augdrake; the facts derived from it
(names, defaults, units, a one-line doc, the masterdata line and the editor's explicit code
lists) can. The table is written by the same reader ``--masterdata FILE`` uses
(augdrake/slocum/masterdata.py), and tests/slocum/test_firmware_tables.py regenerates it from
the vendor file and compares, so the shipped table cannot drift from the file it came from.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from augdrake.slocum.masterdata import read_masterdata  # noqa: E402

DEFAULT_OUT = REPO / "augdrake" / "slocum" / "data" / "twr-10.5.json"


def derive(masterdata: Path) -> str:
    """The table file's text (deterministic: sorted keys, one entry a line)."""
    md = read_masterdata(masterdata)
    d = md.as_dict()
    d["source"] = "Teledyne Webb Research Slocum firmware release 10.5 masterdata"
    out = ['{', f'"source": {json.dumps(d["source"])},',
           f'"masterdata_sn": {json.dumps(d["masterdata_sn"])},', '"behaviors": {']
    blocks = []
    for b, blk in d["behaviors"].items():
        args = ",\n".join(f'  {json.dumps(k)}: {json.dumps(v, sort_keys=True)}'
                          for k, v in blk["args"].items())
        blocks.append(f'{json.dumps(b)}: {{"line": {blk["line"]}, "args": {{\n{args}\n}}}}')
    out.append(",\n".join(blocks))
    out.append('},\n"sensors": {')
    out.append(",\n".join(f'{json.dumps(k)}: {json.dumps(v, sort_keys=True)}'
                          for k, v in d["sensors"].items()))
    out.append('}\n}\n')
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("masterdata", type=Path)
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    a = ap.parse_args(argv)
    text = derive(a.masterdata)
    json.loads(text)
    a.out.write_text(text)
    md = read_masterdata(a.masterdata)
    print(f"{a.out}: {len(md.behaviors)} behaviors, "
          f"{sum(len(v) for v in md.behaviors.values())} b_args, {len(md.sensors)} sensors")
    for ln, msg in md.problems:
        print(f"{a.masterdata}:{ln}: {msg}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
