"""What a self-contained FMU's runtime takes from the build's standard library
(fmus/runtime/collect.py), from an FMU's trace (a module's name and the file of the module
sys.modules holds under it)."""
from __future__ import annotations

from fmus.runtime import collect
from fmus.runtime.collect import STDLIB


def trace(modules: dict) -> dict:
    return {"modules": {name: str(file) if file else None for name, file in modules.items()},
            "maps": []}


def test_a_module_that_puts_another_in_its_place_brings_its_own_source():
    """Python 3.13's collections/abc.py sets sys.modules['collections.abc'] to
    _collections_abc, so the trace names _collections_abc.py for 'collections.abc'; the
    runtime needs collections/abc.py too, which `import collections.abc` runs (was left
    out: 3.13 FMUs failed in a C host with "No module named 'collections.abc'")."""
    for frozen in (False, True):   # 3.13 freezes _collections_abc: no file in the trace
        other = None if frozen else STDLIB / "_collections_abc.py"
        needs = collect.collect([trace({"collections": STDLIB / "collections" / "__init__.py",
                                        "collections.abc": other, "_collections_abc": other})])
        assert STDLIB / "collections" / "abc.py" in needs.stdlib


def test_a_module_is_taken_from_its_file_alone_otherwise():
    """os.path is posixpath (no os/path.py); a frozen or built-in top-level module (no
    file) is in the runtime's libpython: nothing more than the traced files."""
    needs = collect.collect([trace({"os": STDLIB / "os.py", "os.path": STDLIB / "posixpath.py",
                                    "sys": None, "codecs": None})])
    assert {STDLIB / "os.py", STDLIB / "posixpath.py"} <= needs.stdlib
    assert STDLIB / "codecs.py" not in needs.stdlib
    assert not any(p.parent == STDLIB / "os" for p in needs.stdlib)
