"""The C host (auvtrack/check/hosts/fmi2_host.c) on the C test FMUs: its command line and output,
instances in turn and on threads, several FMUs, --leave-alive, --logging-off, the resource
URI, FMI statuses and crashes, Model Exchange (forward Euler with events); always with an
empty environment and returning from main."""
from __future__ import annotations

import math
import os
import shutil
import signal

import fmu_kit
import pytest

from auvtrack.check import c_host


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    return fmu_kit.compile_c_host(tmp_path_factory.mktemp("host"))


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """Extracted FMUs: the ticker variants and the circle, under a path with a space."""
    work = tmp_path_factory.mktemp("fmus")
    fmus = {v or "ticker": fmu_kit.build_ticker(work, v)
            for v in ("", "shared", "stops", "needs_home", "segv_at_unload")}
    fmus["circle"] = fmu_kit.build_c_fmu(work)
    out = {}
    for name, fmu in fmus.items():
        out[name] = work / "extracted here" / name
        fmu_kit.zipfile.ZipFile(fmu).extractall(out[name])
    return out


def run(host, folders, *options, fmus=("ticker",)):
    return fmu_kit.run_c_host(host, [folders[f] for f in fmus], *options)


def values(stdout: str) -> dict[str, str]:
    """'<instance> <name>=<value>' lines -> {'<instance> <name>': value}."""
    return dict(line.split("=", 1) for line in stdout.splitlines())


def ticker_x(steps: int, h: float) -> str:
    """ticker.c's x after the steps, as the host prints it (17 significant digits)."""
    x = 0.0
    for _ in range(steps):
        x += 2.0 * h
    return f"{x:.17g}"


def test_defaults_one_instance_ten_steps_logging_on(host, folders):
    proc = run(host, folders, "--real", "0,3")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == (f"TickerC_1 t=1\nTickerC_1 vr0={ticker_x(10, 0.1)}\n"
                           "TickerC_1 vr3=2\n")
    log = proc.stderr.splitlines()
    uri = folders["ticker"].as_uri() + "/resources"
    assert "%20" in uri
    assert log[0] == f"[TickerC_1] status 0 logAll: resources at {uri}"
    assert log[1:] == [f"[TickerC_1] status 0 logAll: step {n} to t = {n / 10:g}"
                       for n in range(1, 11)]


def test_logging_off(host, folders):
    proc = run(host, folders, "--logging-off", "--steps", 3)
    assert proc.returncode == 0 and proc.stdout == "TickerC_1 t=0.30000000000000004\n"
    assert proc.stderr == ""


@pytest.mark.parametrize("mode", [[], ["--threads"]])
def test_instances_in_turn_and_on_threads_are_independent(host, folders, mode):
    proc = run(host, folders, *mode, "--instances", 4, "--steps", 2000, "--step-size", 0.001,
               "--real", 0, "--logging-off")
    assert proc.returncode == 0, proc.stderr
    got = values(proc.stdout)
    assert got == {key: value for k in range(1, 5)
                   for key, value in ((f"TickerC_{k} t", "2"),
                                      (f"TickerC_{k} vr0", ticker_x(2000, 0.001)))}


def test_instances_that_share_state_show_it(host, folders):
    proc = run(host, folders, "--instances", 2, "--real", 0, "--logging-off", fmus=["shared"])
    got = values(proc.stdout)
    assert proc.returncode == 0
    assert got["TickerC_1 vr0"] == got["TickerC_2 vr0"] == ticker_x(20, 0.1)


def test_several_fmus(host, folders):
    proc = run(host, folders, "--instances", 2, "--real", 0, fmus=["ticker", "circle"])
    assert proc.returncode == 0, proc.stderr
    got = values(proc.stdout)
    assert list(got) == [f"{m}_{k} {v}" for m in ("TickerC", "CircleC") for k in (1, 2)
                         for v in ("t", "vr0")]
    assert got["CircleC_1 vr0"] == got["CircleC_2 vr0"] != got["TickerC_1 vr0"]


def test_a_status_other_than_ok_fails_naming_instance_function_and_status(host, folders):
    proc = run(host, folders, fmus=["needs_home"])
    assert proc.returncode == 2
    assert proc.stdout == "FAIL TickerC_1 fmi2ExitInitializationMode status 3\n"
    assert proc.stderr.splitlines()[-1] == ("[TickerC_1] status 3 logStatusError: HOME is not "
                                            "set")
    stair = run(host, folders, fmus=["stops"])   # fmi2Discard at t = 0.5 s
    assert stair.returncode == 2 and stair.stdout == "FAIL TickerC_1 fmi2DoStep status 2\n"
    assert run(host, folders, "--steps", 5, fmus=["stops"]).returncode == 0


def test_a_crash_at_dlclose_after_the_results_and_leave_alive(host, folders):
    proc = run(host, folders, "--real", 0, fmus=["segv_at_unload"])
    assert proc.returncode == -signal.SIGSEGV
    assert proc.stdout.startswith("TickerC_1 t=1\n")   # flushed before terminate and free
    alive = run(host, folders, "--leave-alive", "--real", 0)
    assert alive.returncode == 0 and alive.stdout.startswith("TickerC_1 t=1\n")


@pytest.mark.parametrize("args", [[], ["--steps"], ["--steps", "x", "D"], ["--bogus", "D"],
                                  ["--instances", "0", "D"], ["--real", "1,,2", "D"],
                                  ["/no/such/folder"]])
def test_usage_errors_return_64(host, args):
    proc = c_host.run_host(host, [], args, timeout=30)
    assert proc.returncode == 64 and proc.stdout == ""
    assert proc.stderr.startswith(("usage: fmi2_host", "fmi2_host: /no/such/folder"))


def test_compiler_from_cc(monkeypatch):
    monkeypatch.setenv("CC", "gcc -O0")
    assert c_host.compiler() == ["gcc", "-O0"]
    monkeypatch.setenv("CC", "no-such-compiler")
    assert c_host.compiler() == ["cc"]


@pytest.fixture(scope="module")
def decay_folders(tmp_path_factory):
    """Extracted Model Exchange FMUs: c_fmu/me/decay.c and one whose events never end."""
    work = tmp_path_factory.mktemp("me")
    out = {}
    for variant in ("", "endless_events"):
        out[variant] = work / (variant or "decay")
        fmu_kit.zipfile.ZipFile(fmu_kit.build_decay(work, variant)).extractall(out[variant])
    return out


@pytest.mark.parametrize("mode", [[], ["--threads"]])
def test_model_exchange_forward_euler_with_events(host, decay_folders, mode):
    """x' = -x from 1, reset to 1 at 0.5 (t = n ln 2), sampled every 0.25 s: at t = 3 s,
    after 4 resets, x = exp(-(3 - 4 ln 2)) (forward Euler: to 1e-2), and the sample of
    t = 3 s is x."""
    proc = fmu_kit.run_c_host(host, [decay_folders[""]], "--model-exchange", *mode,
                              "--instances", 2, "--steps", 3000, "--step-size", 0.001,
                              "--real", "0,7")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    got = values(proc.stdout)
    assert got["Decay_1 t"] == got["Decay_2 t"] == "3"
    x = float(got["Decay_1 vr0"])
    assert got["Decay_2 vr0"] == got["Decay_1 vr7"] == got["Decay_1 vr0"]
    assert abs(x - math.exp(-(3 - 4 * math.log(2)))) < 1e-2, x


def test_model_exchange_failures_and_usage(host, decay_folders, folders):
    endless = fmu_kit.run_c_host(host, [decay_folders["endless_events"]], "--model-exchange")
    assert endless.returncode == 2
    assert endless.stdout == "FAIL Decay_1 event iteration: newDiscreteStatesNeeded stays true\n"
    for fmu, options, element in ((folders["ticker"], ["--model-exchange"], "ModelExchange"),
                                  (decay_folders[""], [], "CoSimulation")):
        proc = fmu_kit.run_c_host(host, [fmu], *options)
        assert proc.returncode == 64 and proc.stdout == ""
        assert proc.stderr.endswith(f"modelDescription.xml: no <{element} modelIdentifier> or "
                                    "no guid\n")


# --- the compiled hosts are kept in the per-user cache ----------------------------------------

@pytest.fixture
def counted_cc(tmp_path, monkeypatch):
    """$CC a wrapper of cc that counts its runs (in tmp_path/runs), a private user cache."""
    wrapper = tmp_path / "counting-cc"
    wrapper.write_text(f'#!/bin/sh\necho run >> "{tmp_path / "runs"}"\nexec {shutil.which("cc")} "$@"\n')
    wrapper.chmod(0o755)
    monkeypatch.setenv("CC", str(wrapper))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    return lambda: len((tmp_path / "runs").read_text().splitlines()) if os.path.exists(
        tmp_path / "runs") else 0


def test_a_host_is_compiled_once_and_linked_into_each_folder(tmp_path, counted_cc):
    for name in ("a", "b", "c"):
        (tmp_path / name).mkdir()
    first, second = c_host.compile_host(tmp_path / "a"), c_host.compile_host(tmp_path / "b")
    assert counted_cc() == 1
    assert first.name == second.name == "fmi2_host" and first.parent != second.parent
    assert first.stat().st_ino == second.stat().st_ino and first.stat().st_mode & 0o111
    c_host.compile_host(tmp_path / "c", flags=["-DDIFFERENT"])   # other flags: compiled again
    c_host.compile_host(tmp_path / "c", version="3.0")          # another version's host too
    assert counted_cc() == 3
    kept = sorted(p.name for p in (tmp_path / "cache" / "auvtrack" / "hosts").rglob("*"))
    assert [k for k in kept if k.endswith("_host")] == ["fmi2_host", "fmi2_host", "fmi3_host"]


def test_a_host_that_does_not_compile_leaves_nothing_in_the_cache(tmp_path, counted_cc):
    with pytest.raises(c_host.HostUnavailable, match="does not compile"):
        c_host.compile_host(tmp_path, flags=["-DNOT A FLAG", "--no-such-option"])
    assert counted_cc() == 1
    assert not [p for p in (tmp_path / "cache").rglob("*") if p.is_file()]
