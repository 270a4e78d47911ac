"""``rotor-sim bag info BAG`` and ``rotor-sim bag reindex DIR`` (like ``ros2 bag``)."""

from __future__ import annotations

import argparse
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``info BAG`` and ``reindex DIR``."""
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="VERB")
    info = verbs.add_parser("info", help="summary of a bag directory or .mcap file")
    info.add_argument("bag", help="bag directory or .mcap file")
    reindex = verbs.add_parser(
        "reindex", help="rebuild metadata.yaml from the .mcap files; recover damaged files"
    )
    reindex.add_argument("bag", help="bag directory")
    reindex.add_argument("--no-recover", action="store_true",
                         help="do not rewrite damaged .mcap files, only list them")


def run(args: argparse.Namespace) -> int:
    """0 when the bag is complete, 1 when it is damaged or unreadable."""
    from rotor_sim.bag.errors import BagError
    from rotor_sim.bag.info import format_info
    from rotor_sim.bag.reader import BagReader
    from rotor_sim.bag.reindex import reindex

    try:
        if args.verb == "info":
            with BagReader(args.bag, strict=False) as reader:
                print(format_info(reader))
                return 1 if reader.problems else 0
        result = reindex(args.bag, recover=not args.no_recover)
    except BagError as exc:
        print(f"rotor-sim bag {args.verb}: {exc}", file=sys.stderr)
        return 1
    for problem in result.recovered:
        print(f"recovered the readable part of {problem}")
    meta = result.metadata
    print(f"wrote {args.bag}/metadata.yaml: {meta.message_count} messages in "
          f"{len(meta.files)} file(s), {len(meta.topics)} topic(s)")
    return 0
