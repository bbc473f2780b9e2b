"""The self-contained step of the FMU build: trace each built (tool-coupled) FMU, lay out
the runtime they need once (``layout.runtime_for``, cached), then pack into each FMU the
core and the packages it imports, each package with the files the whole build uses, so
that FMUs of one build share one interpreter in any load order."""
from __future__ import annotations

import os
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from fmus.runtime import collect, layout, pack, trace


def make_self_contained(fmus: dict[str, Path], runtime_dir: Path, binaries: list[Path],
                        host: Path, cache: Path | None = None) -> layout.Runtime:
    """Rewrite ``fmus`` (model -> .fmu) self-contained, the runtime laid out in
    ``runtime_dir`` (linked from ``cache`` when it holds one of the same inputs); ``host``
    is the trace host (``trace.compile_host``)."""
    with tempfile.TemporaryDirectory(prefix="auvtrack_trace_") as tmp, \
            ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        work = Path(tmp)
        # one trace host process per FMU, as many at once as there are cores
        running = {model: pool.submit(trace.trace, fmu, host, work) for model, fmu in fmus.items()}
        traces = {model: job.result() for model, job in running.items()}
    runtime = layout.runtime_for(collect.collect(list(traces.values())), runtime_dir, cache)
    for model, fmu in fmus.items():
        pack.pack(fmu, runtime, sorted(collect.distributions(traces[model])), binaries)
    return runtime
