"""The README's synopsis of the command line ("The command line") names every option each
subcommand accepts, and none it does not."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from auvtrack import cli

README = Path(__file__).resolve().parents[2] / "README.md"


def synopsis() -> dict[str, set[str]]:
    """Subcommand -> the options its synopsis lines name."""
    text = README.read_text()
    block = text.split("## The command line", 1)[1].split("```sh", 1)[1].split("```", 1)[0]
    options: dict[str, set[str]] = {}
    command = None
    for line in block.splitlines():
        start = re.match(r"auvtrack (\w+)", line)
        if start:
            command = start.group(1)
        line = line.split("#", 1)[0]
        options.setdefault(command, set()).update(re.findall(r"(?<![\w-])(--?[a-z][\w-]*)", line))
    return options


def accepted(name: str) -> set[str]:
    parser = cli._parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices[name]
    return {o for a in sub._actions for o in a.option_strings if o not in ("-h", "--help")}


@pytest.mark.parametrize("name", [c.NAME for c in cli.commands()])
def test_the_readme_synopsis_matches_the_parser(name):
    given = accepted(name)
    listed = synopsis().get(name, set())
    # an option with a short form may be listed by it (plot's -o for --output)
    missing = {o for o in given - listed if not (o == "--output" and "-o" in listed)}
    assert not missing, f"README's synopsis of {name} lacks {sorted(missing)}"
    assert not listed - given, f"README's synopsis of {name} lists {sorted(listed - given)}"
