"""``auvtrack build``: the five FMUs and the paper scenario's SSP."""
from __future__ import annotations

from pathlib import Path

from auvtrack.errors import EXIT_OK

NAME = "build"


def add_parser(sub):
    b = sub.add_parser(NAME, help="build the five FMUs and the paper scenario's .ssp",
                       description="Build the five FMUs (BUILD_DIR/fmus/) and the paper "
                       "scenario as an SSP folder (BUILD_DIR/paper/) and archive "
                       "(BUILD_DIR/paper.ssp). Skipped when the sources are unchanged.")
    b.add_argument("--build-dir", type=Path,
                   help="where to build (default: the per-user cache folder of these "
                   "sources and this Python, ~/.cache/auvtrack/<version>-<digest> on Linux)")
    b.add_argument("--force", action="store_true", help="rebuild even if up to date")
    return b


def execute(args) -> int:
    from auvtrack.build import build
    path = build(args.build_dir, force=args.force)
    print(f"built {path} and {path.parent / 'fmus'}/*.fmu")
    return EXIT_OK
