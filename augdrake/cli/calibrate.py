"""``augdrake calibrate DATA.csv --out VEHICLE.yaml``: fit a flight model to a glider record."""

from __future__ import annotations

import dataclasses

import yaml

from .. import config
from ..errors import InputError
from ..io.flightdata import CSV_HELP
from ..vehicles.flight_params import PitchSensor
from ..vehicles.params import load_vehicle
from ._args import positive_float


def _pair(text, name):
    try:
        a, b = (float(x) for x in text.split(","))
    except ValueError:
        raise InputError(f"expected two numbers 'A,B', got {text!r}", field=name) from None
    return a, b


def _sets(items):
    out = {}
    for it in items or []:
        key, _, val = it.partition("=")
        try:
            out[key.strip()] = float(val)
        except ValueError:
            raise InputError(f"expected NAME=NUMBER, got {it!r}", field="--set") from None
    return out


def add_data_options(p):
    p.add_argument("--depth-window", default="10,auto", metavar="ZMIN,ZMAX",
                   help="calibration/validation window in m (default 10 m to 5 m above the "
                        "deepest point)")
    p.add_argument("--rho0", type=positive_float, default=None,
                   help="constant density for depth rate = -dP/dt/(rho0 g) (default: in situ)")
    p.add_argument("--density", type=positive_float, default=None,
                   help="constant water density if the file has no rho_insitu column")


def depth_window(args):
    lo, _, hi = args.depth_window.partition(",")
    try:
        return float(lo), (None if hi in ("", "auto") else float(hi))
    except ValueError:
        raise InputError(f"expected ZMIN,ZMAX, got {args.depth_window!r}",
                         field="--depth-window") from None


def register(subparsers):
    p = subparsers.add_parser("calibrate", help="fit a flight model to glider data (CSV)")
    p.add_argument("data", help="flight data: " + CSV_HELP)
    p.add_argument("--out", required=True, help="vehicle YAML to write")
    p.add_argument("--mode", choices=("kinematic", "dynamic"), default="kinematic")
    p.add_argument("--fit", default="Cd0,mg", help="steady-state parameters to fit, from "
                   "Cd0, Vg, mg, eps, ah (default Cd0,mg)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="fix a flight_model parameter, e.g. glider_volume_m3=0.06972")
    p.add_argument("--pitch-correction", default="1,0", metavar="GAIN,OFFSET",
                   help="true pitch = GAIN * m_pitch + OFFSET (rad); comet: 0.86,-0.004")
    p.add_argument("--base", default="field", help="vehicle the fit starts from")
    p.add_argument("--trim-pressure", action="store_true",
                   help="add a pressure term T4 p to the trim relation (deep gliders)")
    p.add_argument("--plot", metavar="DIR", help="write measured-vs-model PNGs here")
    add_data_options(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..calibrate import calibrate_dynamic, calibrate_kinematic
    from ..io.flightdata import read_flight_csv
    data = read_flight_csv(args.data, default_density=args.density)
    base = load_vehicle(args.base)
    fp = base.flight_model
    gain, off = _pair(args.pitch_correction, "--pitch-correction")
    fp = dataclasses.replace(fp, pitch_sensor=PitchSensor(gain=gain, offset_rad=off))
    fields = {f.name for f in dataclasses.fields(fp)}
    for k, val in _sets(args.set).items():
        if k not in fields:
            raise InputError(f"unknown flight_model parameter {k!r}", field="--set")
        fp = dataclasses.replace(fp, **{k: val})
    zmin, zmax = depth_window(args)
    kf = calibrate_kinematic(data, fp, fit=args.fit.split(","), zmin=zmin, zmax=zmax,
                             rho0=args.rho0, trim_pressure=args.trim_pressure)
    p = kf.params
    lines = [f"kinematic: n={kf.steady['n']} C_D0={p.cd0:.4f} m_g={p.glider_mass_kg:.3f} kg "
             f"V_g={p.glider_volume_m3 * 1e3:.2f} L eps={p.compressibility_per_pa:.3g}/Pa "
             f"rms_raw={100 * kf.steady['mse'] ** 0.5:.2f} cm/s",
             f"trim: T1={p.pitch_t1_per_m3:.0f}/m3 T2={p.pitch_t2_per_m:.2f}/m "
             f"T3={p.pitch_t3:.4f} T4={p.pitch_t4_per_pa:.3g}/Pa rms={kf.trim_rms_deg:.2f} deg "
             f"(n={kf.trim_n}); lag tau={p.pitch_time_constant_s:.1f} s "
             f"(rms {kf.lag_rms_deg:.2f} deg)",
             f"turn: K={p.turn_gain_per_m:.3f}/m K_a={p.turn_gain_alpha_per_m_rad:.3f}/m/rad "
             f"K_l={p.turn_list_per_m_rad:.4f}/m/rad fin0={p.fin_neutral_rad:.4f} rad"
             + (f" r={kf.turn.r:.2f}" if kf.turn.r is not None else "")]
    for note in (kf.trim_note, kf.turn.note):
        if note:
            lines.append("note: " + note)
    lines.extend("warning: " + w for w in kf.warnings)
    vehicle = dataclasses.replace(base, flight_model=p, model="kinematic")
    if args.mode == "dynamic":
        df = calibrate_dynamic(data, base, p, zmin=zmin, zmax=zmax, rho0=args.rho0,
                               t2_identified=not kf.trim_note)
        vehicle = df.vehicle
        lines.append("dynamic: " + " ".join(f"{k}={v:.5g}" for k, v in df.fitted.items())
                     + f" rms_raw={100 * df.mse ** 0.5:.2f} cm/s")
        lines.extend("note: " + n for n in df.notes)
    from pathlib import Path
    from ..vehicles.ballast import fit_record
    vehicle = dataclasses.replace(vehicle, fitted_on=fit_record(vehicle, data, Path(args.data).name,
                                                                zmin, zmax))
    vehicle = dataclasses.replace(vehicle, name=Path(args.out).stem,
                                  description=f"{args.mode} flight model calibrated on "
                                              f"{Path(args.data).name}")
    import sys
    argv = [Path(a).name if a in (args.data, args.out) else a for a in sys.argv[1:]]
    if not argv or argv[0] != "calibrate":  # called as a library, not from the shell
        argv = ["calibrate", Path(args.data).name]
    import numpy as np
    rho = data.density[np.isfinite(data.density)]
    fitted_on = (f"fitted on {Path(args.data).name}: {len(data)} samples, in-situ density "
                 f"{np.median(rho):.1f} kg/m^3 (median; {rho.min():.1f}-{rho.max():.1f})"
                 + (f", depth rate from rho0 = {args.rho0:g} kg/m^3" if args.rho0 else ""))
    header = "".join(f"# {ln}\n" for ln in [f"augdrake {' '.join(argv)}", fitted_on] + lines)
    with open(args.out, "w") as f:
        f.write(header)
        yaml.safe_dump(config.to_dict(vehicle), f, sort_keys=False)
    for ln in lines:
        print(ln)
    if args.plot:
        from ..validate import plot_validation, validate
        m, s, sim = validate(data, vehicle, args.mode, zmin=zmin, zmax=zmax, rho0=args.rho0)
        for path in plot_validation(s, sim, args.plot, args.mode):
            print(f"wrote {path}")
    return 0
