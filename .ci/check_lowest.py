"""Every requirement of pyproject.toml (dependencies and the test, geotiff, parquet extras) is
pinned in .ci/lowest-constraints.txt at exactly its lower bound, so the lowest-versions step of .ci/run
tests what pyproject promises (a bound raised or added without the pin fails here)."""
import sys
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ci = Path(__file__).resolve().parent
project = tomllib.loads((ci.parent / "pyproject.toml").read_text())["project"]
pins = {}
for line in (ci / "lowest-constraints.txt").read_text().splitlines():
    line = line.split("#")[0].strip()
    if line:
        name, _, version = line.partition("==")
        pins[canonicalize_name(name)] = Version(version)
bad = []
extras = project.get("optional-dependencies", {})
reqs = project["dependencies"] + [r for name in ("test", "geotiff", "parquet")
                                  for r in extras.get(name, [])]
for text in reqs:
    req = Requirement(text)
    if canonicalize_name(req.name) == "augdrake":
        continue                  # an extra made of other extras
    lows = [Version(s.version) for s in req.specifier if s.operator == ">="]
    pin = pins.get(canonicalize_name(req.name))
    if not lows or pin is None or pin != lows[0] or pin not in req.specifier:
        bad.append(f"{text}: pinned {pin}, lower bound {lows[0] if lows else None}")
if bad:
    sys.exit(".ci/lowest-constraints.txt does not match pyproject.toml:\n  " + "\n  ".join(bad))
print(f"lowest versions: {len(pins)} pins match pyproject.toml's bounds")
