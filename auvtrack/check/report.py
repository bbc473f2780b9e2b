"""The report of ``auvtrack check``: one result per check (pass, fail or skip, and why)."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

PASS, FAIL, SKIP = "pass", "fail", "skip"


@dataclass
class Result:
    """One check: its name, pass/fail/skip and why."""
    name: str
    status: str
    detail: str


@dataclass
class Report:
    fmu: str
    role: str | None
    results: list[Result] = field(default_factory=list)
    interfaces: list[str] = field(default_factory=list)   # checked: "cs", "me"
    version: str | None = None   # the FMU's fmiVersion (None: unreadable)

    @property
    def passed(self) -> bool:
        return all(r.status != FAIL for r in self.results)

    def to_dict(self) -> dict:
        return {"fmu": self.fmu, "role": self.role, "fmiVersion": self.version,
                "interfaces": self.interfaces,
                "passed": self.passed, "checks": [asdict(r) for r in self.results]}

    def format(self) -> str:
        width = max(len(r.name) for r in self.results)
        lines = [f"{r.status.upper():4}  {r.name:<{width}}  {r.detail}" for r in self.results]
        counts = {s: sum(r.status == s for r in self.results) for s in (PASS, FAIL, SKIP)}
        lines.append(f"{self.fmu}: {'PASS' if self.passed else 'FAIL'} ({counts[PASS]} passed, "
                     f"{counts[FAIL]} failed, {counts[SKIP]} skipped)")
        return "\n".join(lines)


def listing(items, limit: int = 8) -> str:
    """The first ``limit`` items, '; '-separated, and how many more."""
    items = list(items)
    more = f" and {len(items) - limit} more" if len(items) > limit else ""
    return "; ".join(items[:limit]) + more
