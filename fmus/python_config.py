"""The Python an FMU of ours runs in: ``resources/auvtrack_python.cfg``.

``KEY=VALUE`` lines (``#`` starts a comment; ``path`` and ``site`` repeat), read by our FMI
binary (``fmus/native/fmi2_entry.c``) and by the bundle's ``__init__`` (``bundle_init.py``):

    version     major.minor, which must be the one the binary is compiled for
    libpython   the shared libpython the binary loads in a host that is not Python
    home        PyConfig.home (sys.prefix)
    executable  PyConfig.executable (sys.executable)
    path        the standard library's folders (PyConfig.module_search_paths)
    site        site-packages folders added with ``site.addsitedir`` (numpy, filterpy)
    guid        the model description's GUID, which fmi2Instantiate must be given

and, in a self-contained FMU (``fmus/runtime``), whose paths start with ``@fmu/`` (the
unzipped FMU's folder):

    runtime     the digest of the build's runtime: FMUs of one runtime share an interpreter
    glibc       the oldest glibc the FMU's libraries need, checked by fmi2Instantiate
    preload     a bundled library loaded before libpython unless the process has one of
                that file name (the GCC runtime)
    package     ``name version`` of a bundled package, compared with a Python host's

The build writes one per FMU; ``AUVTRACK_FMU_PYTHON`` may name another file whose keys
replace the FMU's (all ``path`` lines together, likewise each repeated key): ``python -m
fmus.python_config > my-python.cfg`` writes it for the Python that runs the command.
"""
from __future__ import annotations

import os
import subprocess
import sys
import sysconfig

FILE = "auvtrack_python.cfg"
ENVIRONMENT = "AUVTRACK_FMU_PYTHON"
REPEATED = ("path", "site", "preload", "package")


def parse(text: str) -> dict:
    """The keys of a configuration text; repeated keys as lists."""
    config: dict = {key: [] for key in REPEATED}
    seen: set[str] = set()
    for line in text.splitlines():
        if line.startswith("#") or "=" not in line:
            continue
        key, value = (part.strip() for part in line.split("=", 1))
        if key in REPEATED:
            if key not in seen:
                config[key] = []
            config[key].append(value)
        else:
            config[key] = value
        seen.add(key)
    return config


def overlay(base: dict, override: dict, override_text: str) -> dict:
    """``base`` with the keys that ``override_text`` sets replaced by ``override``'s."""
    present = {line.split("=", 1)[0].strip() for line in override_text.splitlines()
               if "=" in line and not line.startswith("#")}
    return {**base, **{key: value for key, value in override.items() if key in present}}


def effective(resources: str) -> dict:
    """The configuration an FMU whose resources folder is ``resources`` runs with."""
    with open(os.path.join(resources, FILE), encoding="utf-8") as f:
        config = parse(f.read())
    other = os.environ.get(ENVIRONMENT)
    if other:
        with open(other, encoding="utf-8") as f:
            text = f.read()
        config = overlay(config, parse(text), text)
    return config


def model_guid(model_description: bytes) -> str:
    """The GUID of a modelDescription.xml ("" none)."""
    from xml.etree import ElementTree
    return ElementTree.fromstring(model_description).get("guid", "")


def render(config: dict) -> str:
    """The file's text for ``config`` (as ``parse`` returns it)."""
    lines = ["# The Python this FMU runs in (fmus/python_config.py explains the keys)"]
    for key, value in config.items():
        for item in (value if key in REPEATED else [value]):
            if item is not None:
                lines.append(f"{key}={item}")
    return "\n".join(lines) + "\n"


def stdlib_paths(executable: str = sys.executable) -> list[str]:
    """The standard library's folders of the Python at ``executable``: its ``sys.path``
    with no site-packages and no script folder (``-I -S``)."""
    out = subprocess.run([executable, "-I", "-S", "-c",
                          "import sys; print('\\n'.join(sys.path))"],
                         capture_output=True, text=True, check=True).stdout
    return [p for p in out.splitlines() if p]


def current() -> dict:
    """The configuration for the Python running this function (and its site-packages)."""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    soname = sysconfig.get_config_var("INSTSONAME") or ""
    shared = bool(sysconfig.get_config_var("Py_ENABLE_SHARED"))
    site = []
    for key in ("purelib", "platlib"):
        path = sysconfig.get_paths()[key]
        if path not in site:
            site.append(path)
    return {
        "version": f"{sys.version_info.major}.{sys.version_info.minor}",
        "libpython": os.path.join(libdir, soname) if shared and soname else "",
        "home": sys.base_prefix,
        "executable": sys.executable,
        "path": stdlib_paths(),
        "site": site,
    }


if __name__ == "__main__":
    sys.stdout.write(render(current()))
