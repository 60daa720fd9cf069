#!/usr/bin/env python3
"""Write the generated airframe files of config/airframes/ (see hexrotor_bringup.analysis.airframe_catalog).

    python scripts/generate_airframes.py            # (re)write them
    python scripts/generate_airframes.py --check    # exit 1 if a shipped file differs
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "hexrotor_control"))

from hexrotor_bringup.analysis.airframe_catalog import rendered_files


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "config" / "airframes", help="output directory")
    parser.add_argument("--check", action="store_true", help="compare instead of writing")
    args = parser.parse_args(argv)
    stale = []
    for name, text in rendered_files().items():
        path = args.out / name
        if args.check:
            if not path.is_file() or path.read_text() != text:
                stale.append(name)
            continue
        path.write_text(text)
        print(f"wrote {path}")
    for name in stale:
        print(f"stale: {args.out / name} (run scripts/generate_airframes.py)", file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
