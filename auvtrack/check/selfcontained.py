"""Check ``self-contained``: does the FMU run where this machine's Pythons are not, and does
it read anything outside its own folder?

The C host (``auvtrack.check.c_host``) runs one instance twice, each with an empty
environment: as the ``C host`` check does, then inside a mount namespace (``unshare``; as
root directly, else in a user namespace of its own) in which an empty tmpfs covers every
folder that holds a Python of this machine, the packages of this one, auvtrack itself and
its build cache (``hidden_folders``), under ``strace``, which lists every file the process
opened. PASS: the hidden run succeeds with the same output as the plain one, and every file
opened outside the FMU's folder is the system's own (``ALLOWED``: the C library and the
dynamic linker's files, /proc, /sys, /dev, the time zone). SKIP when no namespace can be
made, strace is missing (Debian: ``apt-get install strace``) or the plain run fails (that is
the ``C host`` check's FAIL), saying which.
"""
from __future__ import annotations

import glob
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

from auvtrack.check import c_host, child
from auvtrack.check.report import FAIL, PASS, SKIP, Result

NAME = "self-contained"
# what any process of this machine reads: the dynamic linker's cache and the C library's
# own shared objects, the kernel's interfaces, the time zone
ALLOWED_PREFIXES = ("/proc/", "/sys/", "/dev/")
ALLOWED_FILES = ("/etc/ld.so.cache", "/etc/ld.so.preload", "/etc/localtime")
GLIBC = re.compile(r"^(ld-linux[-\w]*\.so\.\d|lib(c|m|dl|pthread|rt|util|resolv|anl|mvec)"
                   r"\.so\.\d+)$")
_OPENED = re.compile(r'^\d+\s+(?:open|openat|openat2|execve)\((?:[^"]*?, )?"([^"]*)"')


def hidden_folders() -> list[str]:
    """The folders the hidden run covers: this Python's prefixes and site-packages, pyenv's
    root, the system's Python libraries, auvtrack's own folder and the user's cache; each
    that exists, none inside another."""
    import auvtrack
    import platformdirs

    try:
        user_cache = platformdirs.user_cache_dir()
    except (RuntimeError, KeyError, OSError):  # no home directory: no user cache to hide
        user_cache = None
    candidates = {sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix,
                  *(sysconfig.get_paths()[key] for key in ("purelib", "platlib", "stdlib")),
                  os.environ.get("PYENV_ROOT", os.path.expanduser("~/.pyenv")),
                  str(Path(auvtrack.__file__).resolve().parents[1]),
                  user_cache, os.path.expanduser("~/.local/lib"),
                  *glob.glob("/usr/lib/python3*"), *glob.glob("/usr/local/lib/python3*"),
                  *glob.glob("/usr/lib64/python3*")}
    folders = sorted({os.path.realpath(c) for c in candidates if c and os.path.isdir(c)})
    return [f for f in folders
            if not any(f != other and f.startswith(other + "/") for other in folders)]


def allowed(path: str) -> bool:
    return (path.startswith(ALLOWED_PREFIXES) or path in ALLOWED_FILES
            or bool(GLIBC.match(os.path.basename(path))) and path.startswith(("/lib", "/usr/lib")))


def outside_files(log: Path, inside: Path, host: Path) -> list[str]:
    """The files strace saw opened (successfully) outside ``inside`` that are not the
    system's own (``allowed``) nor the ``host`` program, in the order first opened."""
    seen: list[str] = [str(host)]
    root = str(inside.resolve()) + "/"
    for line in log.read_text(errors="replace").splitlines():
        found = _OPENED.match(line)
        if not found:
            continue
        path = os.path.normpath(found[1])
        if not path.startswith(root) and not allowed(path) and path not in seen:
            seen.append(path)
    return seen[1:]


def namespace_command() -> list[str] | str:
    """``unshare`` with a mount namespace (and, not as root, a user namespace mapping this
    user to root in it), or why none can be made here."""
    if shutil.which("unshare") is None:
        return "no unshare command (util-linux) to make a mount namespace"
    command = ["unshare", "--mount", "--propagation", "private"]
    if os.geteuid() != 0:
        command[1:1] = ["--user", "--map-root-user"]
    probe = subprocess.run([*command, "true"], capture_output=True, text=True)
    if probe.returncode != 0:
        said = (probe.stderr.strip().splitlines() or ["no reason given"])[-1]
        return f"no mount namespace can be made here ({said})"
    return command


HIDE = 'for d in "$@"; do [ "$d" = -- ] && break; mount -t tmpfs -o size=64k,mode=0755 ' \
       'auvtrack-hidden "$d" || exit 125; shift; done; shift; exec "$@"'


def check_self_contained(path: Path, options: list[str], timeout: float,
                         suffix: str = "", version: str = "2.0") -> Result:
    """The ``self-contained`` check of the FMU at ``path`` (FMI ``version``: its C host);
    ``options`` are the C host's (steps, step size, the Real outputs to print)."""
    name = NAME + suffix
    namespace = namespace_command()
    if isinstance(namespace, str):
        return Result(name, SKIP, namespace)
    strace = shutil.which("strace")
    if strace is None:
        return Result(name, SKIP, "no strace to list the files the FMU opens "
                      "(Debian: apt-get install strace)")
    hidden = hidden_folders()
    with tempfile.TemporaryDirectory(prefix="auvtrack_selfcontained_") as work:
        work = Path(work).resolve()
        if any(str(work).startswith(h + "/") for h in hidden):
            return Result(name, SKIP, f"the temporary folder {work} lies in a folder the "
                          "check hides (set TMPDIR elsewhere)")
        try:
            exe = c_host.compile_host(work, version=version)
        except c_host.HostUnavailable as e:
            return Result(name, SKIP, str(e))
        folder = work / "fmu"
        with zipfile.ZipFile(path) as zf:
            zf.extractall(folder)
        log = work / "opened.log"
        host = [str(exe), *map(str, options), str(folder)]
        try:
            plain = c_host.run_host(exe, [folder], options, timeout)
            if plain.returncode != 0:
                return Result(name, SKIP, "the FMU does not run in the C host even with "
                              "this machine's Pythons visible (check 'C host')")
            cmd = [*namespace, "/bin/sh", "-c", HIDE, "hide", *hidden, "--",
                   strace, "-f", "-qq", "-e", "trace=open,openat,openat2,execve",
                   "-e", "status=successful", "-o", str(log), *host]
            stdout, stderr, code = child.run(cmd, timeout, env={}, cwd=work)
            if code is None:   # the process group (the host under strace) is killed
                raise subprocess.TimeoutExpired(cmd, timeout)
            proc = subprocess.CompletedProcess(cmd, code, stdout, stderr)
        except subprocess.TimeoutExpired:
            return Result(name, FAIL, f"no answer within {timeout:g} s (the FMU hangs?)")
        where = f"with {', '.join(hidden)} hidden"
        if proc.returncode == 125:
            return Result(name, SKIP, f"cannot cover the folders with a tmpfs: "
                          f"{proc.stderr.strip()[-300:]}")
        if proc.returncode != 0:
            said = (proc.stdout + proc.stderr).strip().splitlines()
            reason = next((line for line in said if line.startswith("FAIL ")), None)
            logged = next((line for line in reversed(said) if line.startswith("[")), None)
            detail = "; ".join(x for x in (reason, logged) if x) or f"status {proc.returncode}"
            return Result(name, FAIL, f"the FMU does not run {where}: "
                          f"{detail.replace(str(folder) + '/', '')}")
        if plain.stdout != proc.stdout:
            return Result(name, FAIL, f"the FMU's outputs {where} differ from those of the "
                          "same run with them visible")
        outside = outside_files(log, folder, exe)
        if outside:
            shown = ", ".join(outside[:5]) + (f" and {len(outside) - 5} more"
                                              if len(outside) > 5 else "")
            return Result(name, FAIL, f"the FMU opened {len(outside)} file(s) outside its "
                          f"folder: {shown}")
    return Result(name, PASS, f"ran {where} (empty environment), the same outputs as with them "
                  "visible; no file opened outside its folder but the C library's, /proc, "
                  "/sys, /dev and the time zone")
