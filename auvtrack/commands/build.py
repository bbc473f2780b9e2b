"""``auvtrack build``: our FMUs and the paper scenario's SSP files."""
from __future__ import annotations


from auvtrack.commands.argtypes import path_arg
from auvtrack.errors import EXIT_OK

NAME = "build"


def add_parser(sub):
    b = sub.add_parser(NAME, help="build our FMUs and the paper scenario's .ssp files",
                       description="Build our FMUs (BUILD_DIR/fmus/: the paper's five, "
                       "EkfEstimator and VehicleME) and the paper scenario as an SSP folder "
                       "(BUILD_DIR/paper/) and archive (BUILD_DIR/paper.ssp), and its EKF "
                       "variant (BUILD_DIR/paper_ekf/, paper_ekf.ssp). Skipped when the sources are unchanged. "
                       "The FMUs are self-contained (each carries the Python runtime it "
                       "needs) unless --tool-coupled.")
    b.add_argument("--build-dir", type=path_arg,
                   help="where to build (default: the per-user cache folder of these "
                   "sources and this Python, ~/.cache/auvtrack/<version>-<digest> on Linux)")
    b.add_argument("--force", action="store_true", help="rebuild even if up to date")
    add_kind(b)
    return b


def add_kind(parser) -> None:
    """--tool-coupled, of build and export."""
    parser.add_argument("--tool-coupled", action="store_true",
                        help="small FMUs that run in this machine's Python and this virtual "
                        "environment (needsExecutionTool=\"true\") instead of self-contained "
                        "ones (its own build folder)")


def execute(args) -> int:
    from auvtrack.build import build
    path = build(args.build_dir, force=args.force, tool_coupled=args.tool_coupled)
    print(f"built {path} and {path.parent / 'fmus'}/*.fmu")
    return EXIT_OK
