"""The second way of ``FMU state``, ``reset`` and ``two instances`` (auvtrack.check.by_hand:
fmpy's classes driven by hand) passes the C test FMUs of every version and interface and
fails their broken variants, so that it confirms a true finding and only a true one."""
from __future__ import annotations

import pytest

import fmu_kit
from auvtrack.check.by_hand import verdict

# (builder, interface, the checks its version has)
FMUS = {"types3": (fmu_kit.build_types3, "cs", ["FMU state", "reset", "two instances"]),
        "bounce3": (fmu_kit.build_bounce3, "me", ["FMU state", "reset", "two instances"]),
        "ramp1": (fmu_kit.build_ramp1, "cs", ["reset", "two instances"]),
        "tank1": (fmu_kit.build_tank1, "me", ["two instances"])}
# the broken variant each check must fail on
BROKEN = {"FMU state": "state_keeps_count", "reset": "reset_keeps_count",
          "two instances": "shared"}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    work, fmus = tmp_path_factory.mktemp("by_hand"), {}

    def get(name: str, variant: str = ""):
        if (name, variant) not in fmus:
            build = FMUS[name][0]
            fmus[name, variant] = build(work, variant=variant) if variant else build(work)
        return fmus[name, variant]
    return get


@pytest.mark.parametrize("name, check", [(n, c) for n, (_, _, checks) in FMUS.items()
                                         for c in checks])
def test_by_hand_passes_the_good_and_fails_the_broken(built, tmp_path, name, check):
    interface = FMUS[name][1]
    failed, detail = verdict(str(built(name)), check, interface, 10, None, tmp_path / "good")
    assert not failed, detail
    failed, detail = verdict(str(built(name, BROKEN[check])), check, interface, 10, None,
                             tmp_path / "broken")
    assert failed, detail


def test_by_hand_on_fmi2_model_exchange_with_events_and_a_state(tmp_path):
    fmu = fmu_kit.build_decay(tmp_path, "state")
    for check in ("FMU state", "reset", "two instances"):
        failed, detail = verdict(str(fmu), check, "me", 10, None, tmp_path / check)
        assert not failed, (check, detail)
    broken = fmu_kit.build_decay(tmp_path, "state_keeps_count")
    failed, detail = verdict(str(broken), "FMU state", "me", 10, None, tmp_path / "broken")
    assert failed and "resets" in detail, detail
