"""Campaign files (TOML): which SSP, how long, which parameters vary, which metrics.

::

    [campaign]
    name = "example"            # default: the file's stem
    ssp = "paper"               # a built scenario (paper, paper_ekf) or a path relative to
                                # this file (.ssp, SystemStructure.ssd or its folder); default paper
    stop_time = 120.0           # default: the SSD's DefaultExperiment
    step = 0.1                  # default: the SSD's step size
    algorithm = "jacobi"        # or "gauss-seidel"
    metrics = ["distance_min", "claims"]   # default: every metric (auvtrack.sweep.metrics)
    plots = ["ukf_rmse"]        # metrics plotted against each parameter (default: a few)
    format = "parquet"          # runs.parquet (default) or "csv"

    [parameters]                # the same for every run
    "Controller.desired_distance" = 40.0

    [grid]                      # every combination of these values
    "Sonar.sigma_bearing" = [0.00873, 0.01745, 0.03491]
    "Vehicle.current_speed" = { from = 0.0, to = 0.2, num = 3 }   # evenly spaced

    [random]                    # `draws` random points, each combined with every grid point
    draws = 4
    seed = 1                    # of the draws' generator (fixed: the same file, the same runs)
    "Sonar.sigma_range" = { uniform = [0.3, 0.8] }   # normal = [mu, sigma], loguniform,
                                                     # integers = [lo, hi], choice = [...]
    [seeds]                     # every run above once per seed
    variables = ["Sonar.seed"]  # set to the run's seed (column "seed")
    range = [1, 10]             # inclusive; or values = [1, 5, 9]

Runs: grid points x draws x seeds, in that order (the last varies fastest). Each run has
an id: a digest of the SSP file's content, the times, the algorithm and every parameter
value, so an unchanged run is recognised when a campaign is run again.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from master.errors import MasterError
from master.tomlio import read_toml


MAX_RUNS = 1_000_000  # runs in one campaign (at 0.1 s each about 14 h on 2 cores)


class CampaignError(Exception):
    """A campaign file that cannot be run; the message names the file and the entry."""


_CAMPAIGN_KEYS = {"name", "description", "ssp", "stop_time", "step", "algorithm", "metrics",
                  "plots", "format"}
_SECTIONS = {"campaign", "parameters", "grid", "random", "seeds"}
DISTRIBUTIONS = ("uniform", "loguniform", "normal", "integers", "choice")
ALGORITHMS = ("jacobi", "gauss-seidel")
FORMATS = ("parquet", "csv")


@dataclass(frozen=True)
class RunSpec:
    """One run: its position in the campaign, its id and every parameter it sets."""

    index: int
    run_id: str
    parameters: dict[str, object]       # "Component.variable" -> value (fixed, grid, draws, seed)
    grid_point: tuple                   # the grid values of this run (in [grid] order)
    seed: int | None


@dataclass
class Campaign:
    path: Path
    name: str
    ssp: str | None                     # None or a variant name: the built paper scenario
    stop_time: float | None
    step: float | None
    algorithm: str
    metrics: list[str] | None
    plots: list[str] | None
    format: str
    fixed: dict[str, object] = field(default_factory=dict)
    grid: dict[str, list] = field(default_factory=dict)
    random: dict[str, tuple[str, list]] = field(default_factory=dict)
    draws: int = 0
    random_seed: int = 0
    seed_variables: list[str] = field(default_factory=list)
    seeds: list[int] = field(default_factory=list)
    description: str = ""

    @property
    def swept(self) -> list[str]:
        """The parameters that vary between runs (grid, then random draws)."""
        return [*self.grid, *self.random]

    @property
    def parameter_names(self) -> list[str]:
        return [*self.fixed, *self.grid, *self.random, *self.seed_variables]

    def fit_types(self, types: dict[str, str]) -> None:
        """Fit the values to the FMI types of the variables they set (``types``: name ->
        "Real", "Integer", ...), before any run: a whole number written as a Real for an
        Integer or Enumeration variable (``2.0``; the values of ``{ from, to, num }``, which
        are Reals; a list mixing ``1`` and ``1.5``, read as Reals) is that integer (was:
        refused, ``'2.0' is not an Integer``, so ``{ from, to, num }`` could not set an
        Integer). A distribution of Real numbers for a variable that is not Real is a
        ``CampaignError`` naming it; other values are checked with the runs' values
        (``runner.check_names``)."""
        where = str(self.path)
        for name, value in self.fixed.items():
            self.fixed[name] = _fit(value, types[name])
        for name, values in self.grid.items():
            self.grid[name] = [_fit(v, types[name]) for v in values]
        for name, (kind, args) in self.random.items():
            if kind == "choice":
                self.random[name] = (kind, [_fit(v, types[name]) for v in args])
            elif kind != "integers" and types[name] != "Real":
                raise CampaignError(f"{where}: [random] {name!r}: {kind} draws Real numbers, the "
                                    f"variable is {_article(types[name])} (use integers = "
                                    f"[low, high] or choice = [...])")

    def runs(self, ssp_digest: str) -> list[RunSpec]:
        """Every run of the campaign, in order; ``ssp_digest`` identifies the system."""
        grid_points = list(itertools.product(*self.grid.values())) if self.grid else [()]
        draws = self._draws()
        seeds = self.seeds or [None]
        specs = []
        for point in grid_points:
            for draw in draws:
                for seed in seeds:
                    params = dict(self.fixed)
                    params.update(zip(self.grid, point))
                    params.update(draw)
                    if seed is not None:
                        params.update({v: seed for v in self.seed_variables})
                    specs.append(RunSpec(len(specs), self._run_id(ssp_digest, params), params,
                                         tuple(point), seed))
        return specs

    def _draws(self) -> list[dict[str, object]]:
        if not self.random:
            return [{}]
        import numpy as np

        rng = np.random.default_rng(self.random_seed)
        draws = []
        for _ in range(self.draws):
            draw = {}
            for name, (kind, args) in self.random.items():
                if kind == "uniform":
                    draw[name] = float(rng.uniform(args[0], args[1]))
                elif kind == "loguniform":
                    draw[name] = float(math.exp(rng.uniform(math.log(args[0]), math.log(args[1]))))
                elif kind == "normal":
                    draw[name] = float(rng.normal(args[0], args[1]))
                elif kind == "integers":
                    draw[name] = int(rng.integers(args[0], args[1], endpoint=True))
                else:
                    draw[name] = args[int(rng.integers(0, len(args)))]
            draws.append(draw)
        return draws

    def _run_id(self, ssp_digest: str, params: dict) -> str:
        key = json.dumps({"ssp": ssp_digest, "stop_time": self.stop_time, "step": self.step,
                          "algorithm": self.algorithm,
                          "parameters": sorted((k, repr(v)) for k, v in params.items())})
        return hashlib.sha256(key.encode()).hexdigest()[:16]


def load_campaign(path: str | Path) -> Campaign:
    """Read and check a campaign file (``CampaignError`` names what is wrong)."""
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise CampaignError(f"no such file: {where}")
    try:
        data = read_toml(path, where)
    except MasterError as e:
        raise CampaignError(str(e)) from None
    unknown = set(data) - _SECTIONS
    if unknown:
        raise CampaignError(f"{where}: unknown section(s) {', '.join(sorted(unknown))} "
                            f"(known: {', '.join(sorted(_SECTIONS))})")
    head = _table(data, "campaign", where)
    bad = set(head) - _CAMPAIGN_KEYS
    if bad:
        raise CampaignError(f"{where}: [campaign]: unknown key(s) {', '.join(sorted(bad))}")
    c = Campaign(
        path=path, name=str(head.get("name", path.stem)), ssp=_opt_str(head, "ssp", where),
        stop_time=_opt_positive(head, "stop_time", where), step=_opt_positive(head, "step", where),
        algorithm=str(head.get("algorithm", "jacobi")), metrics=_opt_names(head, "metrics", where),
        plots=_opt_names(head, "plots", where), format=str(head.get("format", "parquet")),
        description=str(head.get("description", "")))
    if c.algorithm not in ALGORITHMS:
        raise CampaignError(f"{where}: [campaign] algorithm {c.algorithm!r}: expected one of "
                            f"{', '.join(ALGORITHMS)}")
    if c.format not in FORMATS:
        raise CampaignError(f"{where}: [campaign] format {c.format!r}: expected one of "
                            f"{', '.join(FORMATS)}")
    for name, value in _table(data, "parameters", where).items():
        c.fixed[_name(name, where, "parameters")] = _scalar(value, f"{where}: [parameters] {name!r}")
    for name, value in _table(data, "grid", where).items():
        c.grid[_name(name, where, "grid")] = _values(value, f"{where}: [grid] {name!r}")
    _load_random(c, _table(data, "random", where), where)
    _load_seeds(c, _table(data, "seeds", where), where)
    names = c.parameter_names
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise CampaignError(f"{where}: {', '.join(dup)} set in more than one section")
    total = math.prod(len(v) for v in c.grid.values()) * max(c.draws, 1) * max(len(c.seeds), 1)
    if total > MAX_RUNS:
        raise CampaignError(f"{where}: {total} runs (grid points x draws x seeds); at most "
                            f"{MAX_RUNS} in one campaign")
    return c


def _load_random(c: Campaign, table: dict, where: str) -> None:
    table = dict(table)
    draws, seed = table.pop("draws", None), table.pop("seed", 0)
    if not table:
        if draws:
            raise CampaignError(f"{where}: [random] draws = {draws} but no parameter to draw")
        return
    if isinstance(draws, bool) or not isinstance(draws, int) or not 1 <= draws <= MAX_RUNS:
        raise CampaignError(f"{where}: [random] needs draws = N (an integer, 1 to {MAX_RUNS})")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise CampaignError(f"{where}: [random] seed must be an integer >= 0")
    c.draws, c.random_seed = draws, seed
    for name, spec in table.items():
        at = f"{where}: [random] {name!r}"
        if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
            raise CampaignError(f"{at}: expected one of {{ {' | '.join(f'{d} = [...]' for d in DISTRIBUTIONS)} }}")
        kind, args = next(iter(spec.items()))
        if not isinstance(args, list) or not args:
            raise CampaignError(f"{at}: {kind} needs a list")
        if kind != "choice":
            if len(args) != 2 or not all(_is_number(a) for a in args):
                raise CampaignError(f"{at}: {kind} needs two numbers")
            lo, hi = args
            if kind in ("uniform", "integers", "loguniform") and not lo <= hi:
                raise CampaignError(f"{at}: {kind} needs low <= high")
            if kind == "loguniform" and not lo > 0:
                raise CampaignError(f"{at}: loguniform needs low > 0")
            if kind == "normal" and not hi >= 0:
                raise CampaignError(f"{at}: normal needs sigma >= 0")
            if kind == "integers" and not all(isinstance(a, int) for a in args):
                raise CampaignError(f"{at}: integers needs two integers")
        else:
            args = _values(args, at)
        c.random[_name(name, where, "random")] = (kind, args)


def _load_seeds(c: Campaign, table: dict, where: str) -> None:
    if not table:
        return
    bad = set(table) - {"variables", "range", "values"}
    if bad:
        raise CampaignError(f"{where}: [seeds]: unknown key(s) {', '.join(sorted(bad))}")
    variables = table.get("variables")
    if (not isinstance(variables, list) or not variables
            or not all(isinstance(v, str) for v in variables)):
        raise CampaignError(f"{where}: [seeds] needs variables = [\"Component.variable\", ...]")
    c.seed_variables = [_name(v, where, "seeds") for v in variables]
    if ("range" in table) == ("values" in table):
        raise CampaignError(f"{where}: [seeds] needs either range = [first, last] or values = [...]")
    if "range" in table:
        r = table["range"]
        if (not isinstance(r, list) or len(r) != 2 or not all(type(x) is int for x in r)
                or not 0 <= r[1] - r[0] < MAX_RUNS):
            raise CampaignError(f"{where}: [seeds] range must be [first, last], integers, first "
                                f"<= last, at most {MAX_RUNS} seeds")
        c.seeds = list(range(r[0], r[1] + 1))
    else:
        v = table["values"]
        if not isinstance(v, list) or not v or not all(type(x) is int for x in v):
            raise CampaignError(f"{where}: [seeds] values must be a list of integers")
        c.seeds = list(v)


def _table(data: dict, name: str, where: str) -> dict:
    value = data.get(name, {})
    if not isinstance(value, dict):
        raise CampaignError(f"{where}: {name} must be a table ([{name}])")
    return value


def _name(name: str, where: str, section: str) -> str:
    comp, dot, var = name.partition(".")
    if not dot or not comp or not var:
        raise CampaignError(f"{where}: [{section}] {name!r}: expected \"Component.variable\"")
    return name


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _scalar(value, at: str):
    if isinstance(value, (bool, str)) or _is_number(value):
        return value
    raise CampaignError(f"{at}: expected a number, a Boolean or a string")


def _values(value, at: str) -> list:
    """A list of values, or { from, to, num } (evenly spaced, both ends included)."""
    if isinstance(value, dict):
        if set(value) != {"from", "to", "num"} or not _is_number(value["from"]) \
                or not _is_number(value["to"]) or type(value["num"]) is not int \
                or not 1 <= value["num"] <= MAX_RUNS:
            raise CampaignError(f"{at}: expected a list or {{ from = a, to = b, num = n }} "
                                f"(n from 1 to {MAX_RUNS})")
        a, b, n = float(value["from"]), float(value["to"]), value["num"]
        return [a + (b - a) * i / (n - 1) if n > 1 else a for i in range(n)]
    if not isinstance(value, list) or not value:
        raise CampaignError(f"{at}: expected a non-empty list of values")
    values = [_scalar(v, at) for v in value]
    if all(_is_number(v) for v in values) and any(isinstance(v, float) for v in values):
        values = [float(v) for v in values]  # one column type: [0, 0.1] is Real
    elif len({type(v) for v in values}) > 1:
        raise CampaignError(f"{at}: values of mixed types")
    return values


def _article(type_name: str) -> str:
    return ("an " if type_name[0] in "AEIOU" else "a ") + type_name


def _fit(value, type_name: str):
    """A whole Real as an integer for an Integer or Enumeration variable (see fit_types)."""
    if type_name in ("Integer", "Enumeration") and isinstance(value, float) and value.is_integer():
        return int(value)
    return value


def _opt_str(head: dict, key: str, where: str) -> str | None:
    v = head.get(key)
    if v is not None and not isinstance(v, str):
        raise CampaignError(f"{where}: [campaign] {key} must be a string")
    return v


def _opt_positive(head: dict, key: str, where: str) -> float | None:
    v = head.get(key)
    if v is None:
        return None
    if not _is_number(v) or not v > 0:
        raise CampaignError(f"{where}: [campaign] {key} must be a number > 0")
    return float(v)


def _opt_names(head: dict, key: str, where: str) -> list[str] | None:
    v = head.get(key)
    if v is None:
        return None
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise CampaignError(f"{where}: [campaign] {key} must be a list of names")
    return list(v)
