"""``augdrake linearize``: steady-glide trim and the reduced linear model (A, B, eigenvalues)."""

from __future__ import annotations

import json
import math

import numpy as np

from ..errors import InputError
from ..linearize import INPUT_NAMES, NEUTRAL_EXPLANATION, REDUCED_NAMES, trim_and_linearize
from ..physics.trim import TrimError
from ..vehicles.params import load_vehicle
from ._args import positive_float

DEFAULT_BALLAST_M3 = 1.576e-4  # the verification cases' dive ballast
DEFAULT_PITCH_DEG = -26.0


def register(sub):
    p = sub.add_parser("linearize", help="trim a steady glide and print the linear model")
    p.add_argument("vehicle", nargs="?", default="verification",
                   help="vehicle YAML or shipped name (default: verification)")
    p.add_argument("--battery", type=float, metavar="M",
                   help="battery offset d_b in m (+ forward); default: solve for --pitch")
    p.add_argument("--pitch", type=float, metavar="DEG",
                   help=f"desired pitch in degrees (default {DEFAULT_PITCH_DEG} when no --battery)")
    p.add_argument("--ballast", type=float, default=DEFAULT_BALLAST_M3, metavar="M3",
                   help=f"ballast V_b in m^3 (+ heavier; default {DEFAULT_BALLAST_M3})")
    p.add_argument("--thrust", type=float, default=0.0, metavar="N", help="thrust in N")
    p.add_argument("--density", type=positive_float, metavar="KG_M3", help="water density")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    params = load_vehicle(args.vehicle)
    if args.battery is not None and args.pitch is not None:
        raise InputError("give --battery or --pitch, not both")
    trim_args = dict(ballast_m3=args.ballast, thrust_n=args.thrust, rho=args.density)
    if args.battery is not None:
        trim_args["battery_m"] = args.battery
    else:
        trim_args["pitch_rad"] = math.radians(
            DEFAULT_PITCH_DEG if args.pitch is None else args.pitch)
    try:
        lin = trim_and_linearize(params, **trim_args)
    except TrimError as e:
        raise InputError(str(e)) from None
    t = lin.trim
    ev = lin.eigenvalues()
    trim = dict(pitch_deg=math.degrees(t.pitch_rad), glide_angle_deg=math.degrees(t.glide_angle_rad),
                speed_m_s=t.speed_m_s, angle_of_attack_deg=math.degrees(t.angle_of_attack_rad),
                u_m_s=t.u_m_s, w_m_s=t.w_m_s, battery_m=t.battery_m, ballast_m3=t.ballast_m3,
                thrust_n=t.thrust_n, density_kg_m3=t.density_kg_m3)
    stable = bool(np.all(ev.real < 0))
    if args.json:
        print(json.dumps(dict(
            vehicle=params.name, trim=trim, states=list(REDUCED_NAMES), inputs=list(INPUT_NAMES),
            A=lin.A.tolist(), B=lin.B.tolist(),
            eigenvalues=[[float(e.real), float(e.imag)] for e in ev],
            modes=lin.mode_labels(), stable=stable, trim_residual=lin.residual,
            neutral_modes=NEUTRAL_EXPLANATION), indent=1))
        return 0
    print(f"vehicle '{params.name}': steady glide trim")
    for k, v in trim.items():
        print(f"  {k:22s} {v: .6g}")
    np.set_printoptions(precision=4, suppress=False, linewidth=140)
    print(f"reduced state  x = [{', '.join(REDUCED_NAMES)}]")
    print(f"inputs         u = [{', '.join(INPUT_NAMES)}]")
    print("A =\n", lin.A)
    print("B =\n", lin.B)
    print("eigenvalues (1/s)        dominant states")
    for e, lab in zip(ev, lin.mode_labels()):
        extra = f"  period {2 * math.pi / abs(e.imag):.1f} s" if abs(e.imag) > 1e-9 else ""
        print(f"  {e.real: .5f} {e.imag:+.5f}j   {lab}{extra}")
    print(("stable: all real parts < 0. " if stable else "UNSTABLE modes present. ")
          + NEUTRAL_EXPLANATION)
    return 0
