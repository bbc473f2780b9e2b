"""``run.json``: what produced a results folder (command, SSP, experiment, parameters,
package versions), written beside results.csv and read by the report."""
from __future__ import annotations

import datetime
import json
import platform
import sys
from importlib import metadata
from pathlib import Path

from auvtrack.paths import write_whole

RUN_RECORD = "run.json"
PACKAGES = ("auvtrack", "fmpy", "pythonfmu", "numpy", "filterpy", "matplotlib", "lxml")


def _platform() -> str:
    """``platform.platform()``'s text without its processor field (``uname -p``, which
    ``platform`` runs as a subprocess on Linux: 5-10 ms at the end of every run): system,
    release, machine and, on Linux, the C library, e.g. Linux-6.1.0-x86_64-with-glibc2.36."""
    named = platform.uname()  # its processor is only looked up when read
    system = named.system
    parts = [system, named.release, named.machine]
    if system == "Linux":
        libc, version = platform.libc_ver()
        if libc:
            parts += ["with", libc + version]
    return "-".join(parts)


def versions() -> dict[str, str]:
    found = {"python": platform.python_version(), "platform": _platform()}
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def write_run_record(out_dir: Path, *, ssp: Path, result, algorithm: str,
                     parameters: dict[str, object], parameter_set: str | None = None) -> Path:
    """Write out_dir/run.json for a finished ``master.simulate`` result."""
    record = {
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "command": sys.argv,
        "ssp": str(Path(ssp).resolve()),
        "parameter_set": parameter_set,
        "algorithm": algorithm,
        "parallel": list(getattr(result, "parallel", [])),
        "start_time": result.start_time,
        "stop_time": result.stop_time,
        "step_size": result.step_size,
        "steps": result.steps,
        "wall_time_s": round(result.wall_time_s, 3),
        "parameters": parameters,
        "versions": versions(),
    }
    text = json.dumps(record, indent=2) + "\n"
    return write_whole(Path(out_dir) / RUN_RECORD, lambda partial: partial.write_text(text))


def read_run_record(results_dir: Path) -> dict:
    """The run record of a results folder, or {} when there is none; ReportError when it
    cannot be read or is not a JSON object whose "parameters" are an object."""
    from auvtrack.errors import ReportError

    path = Path(results_dir) / RUN_RECORD
    if not path.is_file():
        return {}
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise ReportError(f"{path}: cannot read: {e.strerror or e}") from None
    except ValueError as e:  # JSONDecodeError, UnicodeDecodeError
        raise ReportError(f"{path}: not a run record (not JSON: {e})") from None
    if not isinstance(record, dict) or not isinstance(record.get("parameters", {}), dict):
        raise ReportError(f"{path}: not a run record (expected a JSON object whose "
                          "\"parameters\" are an object)")
    return record
