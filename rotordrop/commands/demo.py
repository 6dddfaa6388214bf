"""``rotordrop demo [--out DIR] [--workers N]``: compare, diagnose, add, calibrate and
compare again on the shipped record of the reference rig; writes DIR/report.html."""
from __future__ import annotations

from pathlib import Path

from .common import add_workers_option


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("demo", help="the whole validation story on the shipped demo record")
    parser.add_argument("--out", type=Path, default=Path("rotordrop-demo"),
                        help="output folder (default ./rotordrop-demo)")
    add_workers_option(parser)
    parser.set_defaults(run=run)


def run(args) -> int:
    from ..demo import run_demo   # heavy (matplotlib, for its report): only when the demo runs
    from ..progress import say    # with the demo: tqdm only when it runs
    run_demo(args.out, workers=args.workers, say=say)
    return 0
