"""``dualduct trim`` and ``dualduct reproduce``: the thesis model without MAVLink.

``trim`` exits 0 when the airframe can hover at the attitude, 1 when it cannot, 2 for bad
numbers (roll and yaw within +-180 deg, pitch within +-90 deg: ZYX Euler angles).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from autopilot.cli.console import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, output_folder
from autopilot.config import flag_number


def _trim(args: argparse.Namespace) -> int:
    from autopilot.control.trim import hover_trim
    from autopilot.vehicle.airframe import load_airframe

    if abs(args.attitude[1]) > 90.0:
        print(f"dualduct: argument --attitude: pitch must lie within -90..90 deg (ZYX Euler "
              f"angles), got {args.attitude[1]:g}", file=sys.stderr)
        return EXIT_BAD_INPUT
    airframe = load_airframe(args.airframe)
    roll, pitch, yaw = (math.radians(a) for a in args.attitude)
    trim = hover_trim(airframe, roll, pitch, yaw)
    verdict = EXIT_OK if trim.feasible else EXIT_FAILED
    if args.json:
        print(json.dumps(trim.as_dict(), indent=2))
        return verdict
    c = trim.command
    print(f"hover trim on {airframe.name} at roll {args.attitude[0]:g}, pitch "
          f"{args.attitude[1]:g}, yaw {args.attitude[2]:g} deg")
    print(f"  thrust  T1 {c.thrust[0]:8.2f} N    T2 {c.thrust[1]:8.2f} N    "
          f"(limit {airframe.thrust.maximum:g} N)")
    print(f"  alpha   a1 {math.degrees(c.alpha[0]):8.2f} deg  a2 {math.degrees(c.alpha[1]):8.2f} "
          f"deg  (range {math.degrees(airframe.alpha.minimum):g}.."
          f"{math.degrees(airframe.alpha.maximum):g})")
    print(f"  beta    b1 {math.degrees(c.beta[0]):8.2f} deg  b2 {math.degrees(c.beta[1]):8.2f} "
          f"deg  (range {math.degrees(airframe.beta.minimum):g}.."
          f"{math.degrees(airframe.beta.maximum):g})")
    print(f"  pitch torque from opposite lateral tilts at this thrust: "
          f"+-{trim.pitch_authority:.2f} N m")
    if trim.feasible:
        print("  feasible: yes")
    else:
        print("  feasible: NO")
        for v in trim.violations:
            print(f"    {v}")
    return verdict


def _reproduce(args: argparse.Namespace) -> int:
    from autopilot.analysis.reproduce import LAWS, MISSIONS, Case, simulate, write_plots
    from autopilot.vehicle.airframe import load_airframe

    airframe = load_airframe(args.airframe)
    missions = args.missions or list(MISSIONS)
    laws = args.laws or list(LAWS)
    cases = [Case(m, law, dist, args.duration) for m in missions for dist in (False, True)
             for law in laws]
    out_dir = output_folder(args.out, "--out") if args.out else None
    rows = []
    if not args.json:
        print(f"{'mission':8} {'law':9} {'d(t)':8} {'max|e| 0-5s':>12} {'max|e| 5-10s':>13} "
              f"{'max|e| last5s':>14} {'RMS e':>9} {'rho_hat':>8} {'peak T [N]':>11}")
    for case in cases:
        run = simulate(case, airframe)
        rows.append(run.metrics)
        if out_dir:
            write_plots(run, out_dir)
        if not args.json:
            print(_row(run.metrics), flush=True)
    if args.json:
        print(json.dumps([_finite_or_null(r) for r in rows], indent=2, allow_nan=False))
    elif out_dir:
        print(f"plots written to {out_dir}/")
    return EXIT_OK


def _row(m: dict) -> str:
    """One table row; a diverged case shows the windows it completed, then when and why."""
    from autopilot.analysis.reproduce import divergence_text

    dist = "5 sin t" if m["disturbed"] else "none"
    head = f"{m['mission']:8} {m['law']:9} {dist:8}"
    cells = [f"{m['max_err_first_5s']:12.3g}", f"{m['max_err_5_10s']:13.3g}",
             f"{m['max_err_last_5s']:14.3g}"]
    if not m["diverged"]:
        return " ".join([head, *cells, f"{m['rms_err']:9.3g}", f"{m['final_rho_hat']:8.3g}",
                         f"{m['peak_thrust_n']:11.4g}"])
    flown = [c for c in cells if c.strip() != "inf"]
    return " ".join([head, *flown, divergence_text(m)])


def _finite_or_null(row: dict) -> dict:
    """JSON has no inf or nan (json.dumps would write Infinity): such metrics become null."""
    return {k: None if isinstance(v, float) and not math.isfinite(v) else v
            for k, v in row.items()}


def add_trim(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("trim", help="hover trim and feasibility at an attitude")
    p.add_argument("--airframe", default="default", help="packaged name or YAML path")
    p.add_argument("--attitude", nargs=3, type=flag_number(-180.0, 180.0),
                   default=[0.0, 0.0, 0.0],
                   metavar=("ROLL", "PITCH", "YAW"), help="degrees, FRD (pitch + nose up)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_trim)


def add_reproduce(sub: argparse._SubParsersAction) -> None:
    from autopilot.analysis.reproduce import LAWS, MISSIONS

    p = sub.add_parser("reproduce", help="the thesis simulations on the control model")
    p.add_argument("--airframe", default="thesis_table", help="default: thesis Table 1")
    p.add_argument("--missions", nargs="+", choices=MISSIONS, help="default: all")
    p.add_argument("--laws", nargs="+", choices=LAWS, help="default: all")
    p.add_argument("--duration", type=flag_number(10.0, 3600.0), default=30.0,
                   help="seconds per run (10..3600; metrics use 5 s windows)")
    p.add_argument("--out", help="write thesis-style PNG plots to this folder")
    p.add_argument("--json", action="store_true", help="print a JSON list")
    p.set_defaults(func=_reproduce)
