"""``augdrake validate DATA.csv --vehicle V.yaml``: replay measured actuators, compare."""

from __future__ import annotations

import json

from .calibrate import add_data_options, depth_window
from ..io.flightdata import CSV_HELP
from ..vehicles.params import load_vehicle

KEYS = ("w_rms_cm_s", "w_rms60_cm_s", "speed_rms_cm_s", "speed_bias_cm_s", "pitch_rms_deg",
        "turn_rate_err_dive_deg_s", "turn_rate_err_climb_deg_s", "turn_rate_obs_dive_deg_s",
        "turn_rate_model_dive_deg_s", "turn_rate_obs_climb_deg_s", "turn_rate_model_climb_deg_s",
        "heading_rms_deg", "roll_obs_dive_deg", "roll_model_dive_deg", "roll_obs_climb_deg",
        "roll_model_climb_deg", "roll_per_fin_obs_dive", "roll_per_fin_model_dive",
        "roll_per_fin_obs_climb", "roll_per_fin_model_climb") + tuple(
            k for d in ("dive", "climb") for w in ("obs", "model")
            for k in (f"turn_per_fin_{w}_{d}", f"turn_zero_fin_{w}_{d}_deg_s"))


def register(subparsers):
    p = subparsers.add_parser("validate", help="replay glider data through a flight model")
    p.add_argument("data", help="flight data: " + CSV_HELP)
    p.add_argument("--vehicle", required=True, help="vehicle YAML (or shipped name)")
    p.add_argument("--mode", choices=("kinematic", "dynamic"), default=None,
                   help="default: the vehicle file's model")
    p.add_argument("--json", action="store_true", help="print the numbers as JSON")
    p.add_argument("--plot", metavar="DIR", help="write measured-vs-model PNGs here")
    add_data_options(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..io.flightdata import read_flight_csv
    from ..validate import plot_validation, validate
    v = load_vehicle(args.vehicle)
    data = read_flight_csv(args.data, default_density=args.density)
    mode = args.mode or v.model
    zmin, zmax = depth_window(args)
    m, s, sim = validate(data, v, mode, zmin=zmin, zmax=zmax, rho0=args.rho0)
    m["mode"] = mode
    if args.json:
        print(json.dumps(m, indent=1))
    else:
        for k in KEYS + ("w_rms60_all_gt3m_cm_s", "w_bias_cm_s", "n", "speed_n", "pitch_n"):
            val = m.get(k)
            print(f"{k:24s} {val:.3f}" if isinstance(val, float) else f"{k:24s} {val}")
        print(f"{'casts':24s} {len(m['casts'])} (per-cast medians with --json)")
    if args.plot:
        for path in plot_validation(s, sim, args.plot, mode):
            print(f"wrote {path}")
    return 0
