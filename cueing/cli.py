"""The ``cueing`` command line."""

from __future__ import annotations

import argparse
import sys

from cueing.errors import ToolkitError


def _figures(args) -> int:
    from cueing.figures import draw_seed_figures

    print(f"Redrawing Gum 1973 Figures 25-40 into {args.out}/")
    paths = draw_seed_figures(args.out)
    print(f"wrote {len(paths)} PNG files to {args.out}/")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cueing", description="Motion cueing for simulator motion platforms.")
    sub = parser.add_subparsers(dest="command", required=True)
    figures = sub.add_parser("figures", help="redraw the figures of a reference report")
    figures.add_argument("which", choices=["seed"], help="seed: Gum 1973, Figures 25-40")
    figures.add_argument("--out", default="seed-figures", help="output directory (default: seed-figures)")
    figures.set_defaults(run=_figures)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except ToolkitError as error:  # every error raised on purpose
        print(f"cueing: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
