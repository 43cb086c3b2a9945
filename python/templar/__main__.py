"""``python -m templar sweep ...``: the command-line front of ``templar.sweep`` (see
``python -m templar sweep --help``)."""

from __future__ import annotations

import sys

from .sweeps import main

if __name__ == "__main__":
    if sys.argv[1:2] != ["sweep"]:
        print("usage: python -m templar sweep [--help | options]", file=sys.stderr)
        raise SystemExit(2)
    raise SystemExit(main(sys.argv[2:]))
