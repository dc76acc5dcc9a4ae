# `dyncal cycle export|show`: a drive cycle through the vehicle model -> n_eng / tq_dem at 10 Hz.
"""The ``cycle`` verb.

``dyncal cycle export eudc|nedc|udc|random-steps|PATH.csv [--vehicle PATH] [--seed S] -o out.csv [--json]``
writes the operating trajectory ``time_s,speed_kmh,n_eng,tq_dem``;
``dyncal cycle show NAME|PATH [--vehicle PATH] [--seed S] [-o plot.png] [--json]`` prints its
headline figures and optionally plots speed, engine speed and torque demand.
"""

from __future__ import annotations

import io
from pathlib import Path

from ..errors import UserInputError
from ..fileio import write_bytes_atomic
from . import emit_json

_CYCLE_HELP = "eudc, nedc, udc, random-steps, or a CSV file with columns time_s,speed_kmh"


def register(subparsers) -> None:
    """Add ``cycle export`` and ``cycle show``."""
    p = subparsers.add_parser("cycle", help="drive cycle -> engine speed + torque demand at 10 Hz")
    verbs = p.add_subparsers(dest="cycle_command", metavar="ACTION")
    verbs.required = True

    def common(q):
        q.add_argument("cycle", metavar="CYCLE", help=_CYCLE_HELP)
        q.add_argument("--vehicle", metavar="PATH", default=None,
                       help="vehicle TOML (default: the shipped c-segment car)")
        q.add_argument("--seed", type=int, default=0, help="seed of random-steps (default 0)")
        q.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    ex = verbs.add_parser("export", help="write time_s,speed_kmh,n_eng,tq_dem as CSV")
    common(ex)
    ex.add_argument("-o", "--output", required=True, metavar="OUT.csv", help="CSV to write")
    ex.set_defaults(func=run_export)

    sh = verbs.add_parser("show", help="print the cycle's figures, optionally plot it")
    common(sh)
    sh.add_argument("-o", "--output", default=None, metavar="PLOT.png",
                    help="also write a PNG plot of speed, n_eng and tq_dem")
    sh.set_defaults(func=run_show)


def _trajectory(args):
    from ..cycles import load_vehicle, operating_trajectory

    vehicle = load_vehicle(args.vehicle) if args.vehicle else None
    return operating_trajectory(args.cycle, vehicle=vehicle, seed=args.seed)


def _check_output(path: str, option: str = "-o") -> Path:
    out = Path(path)
    if out.is_dir():
        raise UserInputError("is a folder; expected a file name", source=f"{option} {path}")
    return out


def run_export(args) -> int:
    """Write the trajectory CSV and report its figures."""
    out = _check_output(args.output)
    traj = _trajectory(args)
    traj.to_csv(out)
    summary = traj.summary()
    if args.json:
        emit_json({**summary, "output": str(out)})
    else:
        print(f"wrote {out}: {_one_line(summary)}")
    return 0


def run_show(args) -> int:
    """Print the trajectory's figures; plot it with ``-o``."""
    out = _check_output(args.output) if args.output else None
    traj = _trajectory(args)
    summary = traj.summary()
    if out is not None:
        write_bytes_atomic(out, _plot_png(traj))
    if args.json:
        emit_json({**summary, "plot": str(out) if out else None})
        return 0
    print(_one_line(summary))
    if out is not None:
        print(f"plot: {out}")
    return 0


def _one_line(s: dict) -> str:
    parts = [f"{s['name']}", f"{s['duration_s']:g} s", f"{s['samples']} samples",
             f"n_eng {s['n_eng_min']:.0f}..{s['n_eng_max']:.0f} rpm",
             f"tq_dem {s['tq_dem_min']:.1f}..{s['tq_dem_max']:.1f} Nm"]
    if s["distance_km"] is not None:
        parts.append(f"{s['distance_km']:.3f} km, up to {s['speed_max_kmh']:g} km/h")
    else:
        parts.append("no vehicle speed")
    return ", ".join(parts)


def _plot_png(traj) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 7), dpi=100)
    axes = fig.subplots(3, 1, sharex=True)
    rows = [("speed_kmh", "speed [km/h]"), ("n_eng", "n_eng [rpm]"), ("tq_dem", "tq_dem [Nm]")]
    for ax, (col, label) in zip(axes, rows):
        ax.plot(traj.time_s, getattr(traj, col), linewidth=0.9)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title(f"{traj.name}: operating trajectory at 10 Hz")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    buf = io.BytesIO()
    # No software/date metadata, so the same trajectory gives the same PNG bytes.
    fig.savefig(buf, format="png", metadata={"Software": None})
    return buf.getvalue()
