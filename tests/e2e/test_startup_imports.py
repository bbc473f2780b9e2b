"""What the command line imports before it runs anything: counted, not timed (a guard that
does not drift with the machine). Help texts and the version need none of the scientific or
FMI packages (fmpy and numpy alone were 0.17 s of every command's start-up)."""
import subprocess
import sys

import pytest

HEAVY = {"fmpy", "numpy", "scipy", "networkx", "pyarrow", "jinja2", "matplotlib", "pandas",
         "lxml", "filterpy", "pythonfmu", "xmlschema", "tqdm"}


def imported(*args: str) -> set[str]:
    """The modules ``auvtrack ARGS`` imports (``python -X importtime``)."""
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "auvtrack", *args],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return {line.split("|")[2].strip() for line in proc.stderr.splitlines()
            if line.startswith("import time:") and "|" in line} - {"package"}


@pytest.mark.parametrize("args", [["--help"], ["--version"], ["run", "--help"],
                                  ["check", "--help"], ["sweep", "--help"],
                                  ["export", "--help"], ["build", "--help"]])
def test_help_and_version_import_no_scientific_or_fmi_package(args):
    got = imported(*args)
    assert {"auvtrack.cli", "argparse"} <= got
    assert {name.split(".")[0] for name in got} & HEAVY == set()
    assert ("importlib.metadata" in got) == (args == ["--version"])  # only when asked
