"""The report of ``auvtrack check``: one result per check (pass, fail, warn or skip, and why).

A failed check is a finding of one of two severities (docs/compliance.md, "Severity"):

* ``error``: the FMU breaks a rule of its standard (a "shall"/"must"); ``rule`` names it,
  e.g. "FMI 2.0 §2.1.8: fmi2SetFMUstate ... uses it as actual new FMU state";
* ``warning``: good practice or what hosts expect, not a rule of the standard (``rule`` says
  why it is only a warning).

A warning is reported as ``WARN`` and does not fail the report, unless ``strict`` (``auvtrack
check --strict``), when it is a ``FAIL`` as an error is.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

PASS, FAIL, SKIP, WARN = "pass", "fail", "skip", "warn"
ERROR, WARNING = "error", "warning"


@dataclass
class Result:
    """One check: its name, pass/fail/skip, why, and for a failure its severity ("error" or
    "warning") and the rule it rests on."""
    name: str
    status: str
    detail: str
    severity: str | None = None
    rule: str | None = None

    def __post_init__(self) -> None:
        if self.status == FAIL and self.severity is None:
            self.severity = ERROR

    def shown(self, strict: bool = False) -> str:
        """The status reported: a warning is WARN unless ``strict``."""
        if self.status == FAIL and self.severity == WARNING and not strict:
            return WARN
        return self.status


def finding(name: str, detail: str, severity: str, rule: str) -> Result:
    """A failed check of the given severity and rule."""
    return Result(name, FAIL, detail, severity, rule)


def as_finding(result: Result, severity: str, rule: str) -> Result:
    """``result`` with a severity and rule if it failed (a pass or skip unchanged)."""
    if result.status != FAIL:
        return result
    return replace(result, severity=severity, rule=rule)


@dataclass
class Report:
    fmu: str
    role: str | None
    results: list[Result] = field(default_factory=list)
    interfaces: list[str] = field(default_factory=list)   # checked: "cs", "me"
    version: str | None = None   # the FMU's fmiVersion (None: unreadable)
    strict: bool = False         # warnings fail too

    @property
    def passed(self) -> bool:
        return all(r.shown(self.strict) != FAIL for r in self.results)

    def to_dict(self) -> dict:
        checks = [{"name": r.name, "status": r.shown(self.strict), "detail": r.detail,
                   "severity": r.severity, "rule": r.rule} for r in self.results]
        return {"fmu": self.fmu, "role": self.role, "fmiVersion": self.version,
                "interfaces": self.interfaces, "strict": self.strict,
                "passed": self.passed, "checks": checks}

    def format(self) -> str:
        width = max(len(r.name) for r in self.results)
        lines = []
        for r in self.results:
            shown = r.shown(self.strict)
            rule = f" [{r.rule}]" if r.rule and shown in (FAIL, WARN) else ""
            lines.append(f"{shown.upper():4}  {r.name:<{width}}  {r.detail}{rule}")
        counts = {s: sum(r.shown(self.strict) == s for r in self.results)
                  for s in (PASS, FAIL, WARN, SKIP)}
        warned = f", {counts[WARN]} warned" if counts[WARN] else ""
        lines.append(f"{self.fmu}: {'PASS' if self.passed else 'FAIL'} ({counts[PASS]} passed, "
                     f"{counts[FAIL]} failed{warned}, {counts[SKIP]} skipped)")
        return "\n".join(lines)


def listing(items, limit: int = 8) -> str:
    """The first ``limit`` items, '; '-separated, and how many more."""
    items = list(items)
    more = f" and {len(items) - limit} more" if len(items) > limit else ""
    return "; ".join(items[:limit]) + more
