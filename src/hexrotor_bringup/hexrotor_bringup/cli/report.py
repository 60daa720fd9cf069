"""`hexrotor report BAG`: a flight report with figures from a recorded bag alone (docs/reports.md).

BAG is a rosbag2 directory (metadata.yaml + .mcap) or a lone .mcap file. The report goes to
-o DIR (default BAG/report, or NAME_report beside a .mcap file): report.md, report.json (with
the flat metrics that maneuver criteria check), PNG figures and plotjuggler_layout.xml. The
airframe is --airframe if given, else the bag's (its airframe.yaml attachment, else the
allocator's airframe.* parameters), else paper_hexrotor. Every metric and figure: docs/reports.md.
"""
from __future__ import annotations

import argparse

from hexrotor_bringup.cli.ament import CliError


def register(subparsers: argparse._SubParsersAction) -> None:
    cmd = subparsers.add_parser("report", help="flight report (markdown, JSON metrics, figures) from a bag",
                                description=__doc__.split("\n\n", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    cmd.add_argument("bag", metavar="BAG", help="rosbag2 directory or .mcap file")
    cmd.add_argument("-o", "--output", metavar="DIR", help="output directory (default BAG/report)")
    cmd.add_argument("--airframe", metavar="NAME",
                     help="airframe name in config/airframes or a file; overrides the bag's (default: from the bag, "
                          "else paper_hexrotor)")
    cmd.add_argument("--ns", "--namespace", dest="namespace", metavar="NS",
                     help="vehicle namespace when the bag holds several (e.g. /hexrotor)")
    cmd.add_argument("--no-figures", action="store_true", help="skip the PNG figures (faster)")
    cmd.set_defaults(func=run_report)


def run_report(args: argparse.Namespace) -> int:
    from hexrotor_control.model.airframe import AirframeError
    from hexrotor_control.model.params import ParamsFileError

    from hexrotor_bringup.reporting.bag_reader import BagError
    from hexrotor_bringup.reporting.report import build_report, default_output

    out = args.output or default_output(args.bag)
    try:
        report = build_report(args.bag, out, airframe=args.airframe, namespace=args.namespace,
                              figures=not args.no_figures)
    except BagError as exc:
        raise CliError(str(exc)) from None
    except (AirframeError, ParamsFileError) as exc:
        raise CliError(f"airframe: {exc}") from None
    metrics = report["metrics"]
    print(f"report written to {out}/report.md (and report.json, {sum(1 for f in report['figures'] if f['file'])} "
          "figures)")
    print(f"  {report['bag']['duration']:.2f} s of odometry, {len(report['steps'])} step(s); position error max "
          f"{metrics['position_error.max']:.3g} m, final {metrics['position_error.final']:.3g} m; attitude error "
          f"max {metrics['attitude_error_deg.max']:.3g} deg")
    if report["episodes_available"]:
        print(f"  saturated {metrics['saturated.seconds']:.3g} s, infeasible {metrics['infeasible.seconds']:.3g} s,"
              f" failsafe {metrics['failsafe.seconds']:.3g} s")
    if report["missing_topics"]:
        print(f"  missing: {', '.join(report['missing_topics'])}")
    return 0
