"""Helpers for the master tests: write SSDs, SSVs and .ssp archives, read results."""
from __future__ import annotations

import csv
import shutil
import tempfile
import zipfile
from pathlib import Path

NS = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
      'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
      'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
      'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"')

# connectors of the test FMUs: name -> (kind, type)
CONNECTORS = {
    "source": [("y", "output", "Real"), ("n", "output", "Integer"), ("flag", "output", "Boolean")],
    "gain": [("u", "input", "Real"), ("y", "output", "Real")],
    "integrator": [("u", "input", "Real"), ("x", "output", "Real")],
    "probe": [("ri", "input", "Real"), ("ii", "input", "Integer"), ("bi", "input", "Boolean"),
              ("ro", "output", "Real"), ("io", "output", "Integer"), ("bo", "output", "Boolean")],
    "stepper": [("u", "input", "Real"), ("x", "output", "Real"), ("steps", "output", "Integer")],
    "c": [("u", "input", "Real"), ("y", "output", "Real"), ("x", "output", "Real"),
          ("n", "output", "Integer"), ("mode_out", "output", "Enumeration name=\"Mode\""),
          ("level_in", "input", "Enumeration name=\"Level\""), ("level_echo", "output", "Integer"),
          ("b_in", "input", "Boolean"), ("b_out", "output", "Boolean")],
}


def parameter_set(params: list[tuple[str, str, str]], name: str = "params") -> str:
    """An ssv:ParameterSet element; params are (name, SSV type, value text)."""
    body = "".join(f'<ssv:Parameter name="{n}"><ssv:{t} value="{v}"/></ssv:Parameter>'
                   for n, t, v in params)
    return (f'<ssv:ParameterSet version="1.0" name="{name}"><ssv:Parameters>{body}'
            '</ssv:Parameters></ssv:ParameterSet>')


def ssv_file(path: Path, params: list[tuple[str, str, str]]) -> Path:
    path.write_text(f'<?xml version="1.0" encoding="UTF-8"?>\n'
                    + parameter_set(params).replace("<ssv:ParameterSet ", f"<ssv:ParameterSet {NS} ", 1))
    return path


def component(name: str, kind: str, source: str | None = None, *, connectors=None,
              inline: list | None = None, ssv: list[str] = (), typed: bool = True) -> str:
    """An ssd:Component of test FMU ``kind`` ("source", ...), FMU at ``source``."""
    source = source or f"{kind}.fmu"
    conns = "".join(
        f'<ssd:Connector name="{n}" kind="{k}">{f"<ssc:{t}/>" if typed else ""}</ssd:Connector>'
        for n, k, t in (connectors if connectors is not None else CONNECTORS[kind]))
    bindings = ""
    if inline:
        bindings += f"<ssd:ParameterBinding><ssd:ParameterValues>{parameter_set(inline)}</ssd:ParameterValues></ssd:ParameterBinding>"
    for href in ssv:
        bindings += f'<ssd:ParameterBinding source="{href}"/>'
    if bindings:
        bindings = f"<ssd:ParameterBindings>{bindings}</ssd:ParameterBindings>"
    return (f'<ssd:Component name="{name}" source="{source}">'
            f"<ssd:Connectors>{conns}</ssd:Connectors>{bindings}</ssd:Component>")


def connection(start: str, end: str, transform: str = "", suppress: bool = False) -> str:
    """An ssd:Connection ``Elem.conn`` -> ``Elem.conn``; ``suppress``: suppressUnitConversion."""
    (se, sc), (ee, ec) = start.split("."), end.split(".")
    extra = ' suppressUnitConversion="true"' if suppress else ""
    return (f'<ssd:Connection startElement="{se}" startConnector="{sc}" endElement="{ee}" '
            f'endConnector="{ec}"{extra}>{transform}</ssd:Connection>')


def with_solver(element: str, rtol: str = "1e-10") -> str:
    """An ssd:Component with our Solver annotation (CVode at ``rtol``; ``master.fmi.me``)."""
    return element.replace("</ssd:Component>", solver_annotation(rtol) + "</ssd:Component>")


def solver_annotation(rtol: str = "1e-10") -> str:
    return ('<ssd:Annotations><ssc:Annotation type="org.auvtrack.master">'
            '<mst:Solver xmlns:mst="urn:auvtrack:ssp:master" method="cvode" '
            f'relativeTolerance="{rtol}"/></ssc:Annotation></ssd:Annotations>')


def write_system(folder: Path, files: dict[str, Path], components, connections, *,
                 stop: float, step: float) -> Path:
    """``folder``/SystemStructure.ssd of ``components`` and ``connections``, with copies of
    ``files`` (name in the folder -> FMU)."""
    folder.mkdir()
    for name, path in files.items():
        shutil.copy(path, folder / name)
    (folder / "SystemStructure.ssd").write_text(
        ssd(components, connections, stop=str(stop), step=str(step)))
    return folder / "SystemStructure.ssd"


def units(**defs: str) -> str:
    """An ssd:Units element: units(km='m="1" factor="1000"') -> <ssc:Unit name="km">..."""
    body = "".join(f'<ssc:Unit name="{n}"><ssc:BaseUnit {b}/></ssc:Unit>' for n, b in defs.items())
    return f"<ssd:Units>{body}</ssd:Units>"


def system(name: str, elements: list[str], connections: list[str] = (), connectors=(),
           bindings: str = "") -> str:
    """A nested ssd:System; connectors are (name, kind, type)."""
    conns = "".join(f'<ssd:Connector name="{n}" kind="{k}"><ssc:{t}/></ssd:Connector>' for n, k, t in connectors)
    return (f'<ssd:System name="{name}">' + (f"<ssd:Connectors>{conns}</ssd:Connectors>" if conns else "")
            + bindings + f"<ssd:Elements>{''.join(elements)}</ssd:Elements>"
            + (f"<ssd:Connections>{''.join(connections)}</ssd:Connections>" if connections else "")
            + "</ssd:System>")


def ssd(components: list[str], connections: list[str] = (), *, start="0.0", stop="1.0",
        step: str | None = "0.1", unit_defs: str = "", system_bindings: str = "") -> str:
    """A SystemStructure.ssd text; components and connections as from the helpers above."""
    ann = ""
    if step is not None:
        ann = ('<ssd:Annotations><ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>'
               f'<osp:FixedStepAlgorithm baseStepSize="{step}"/></osp:Algorithm></ssc:Annotation>'
               "</ssd:Annotations>")
    times = (f' startTime="{start}"' if start is not None else "") + \
            (f' stopTime="{stop}"' if stop is not None else "")
    conns = f"<ssd:Connections>{''.join(connections)}</ssd:Connections>" if connections else ""
    # one element per line, so schema errors have meaningful line numbers
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription {NS} version="1.0" name="test">\n'
            f'<ssd:System name="sys">\n{system_bindings}<ssd:Elements>\n' + "\n".join(components) + "\n</ssd:Elements>\n"
            f"{conns}\n</ssd:System>\n{unit_defs}<ssd:DefaultExperiment{times}>{ann}</ssd:DefaultExperiment>\n"
            "</ssd:SystemStructureDescription>\n")


def system_folder(folder: Path, fmus: dict[str, Path], ssd_text: str, kinds=None) -> Path:
    """A folder with SystemStructure.ssd and copies of the test FMUs (``kind``.fmu)."""
    folder.mkdir(parents=True, exist_ok=True)
    for kind in (kinds or fmus):
        shutil.copy(fmus[kind], folder / f"{kind}.fmu")
    (folder / "SystemStructure.ssd").write_text(ssd_text)
    return folder / "SystemStructure.ssd"


def zip_folder(folder: Path, archive: Path) -> Path:
    with zipfile.ZipFile(archive, "w") as z:
        for f in sorted(folder.rglob("*")):
            if f.is_file():
                z.write(f, f.relative_to(folder).as_posix())
    return archive


def read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def column(path: Path, name: str) -> list[float]:
    header, rows = read_csv(path)
    i = header.index(name)
    return [float(r[i]) for r in rows]


def master_temp_dirs() -> set[str]:
    """The master's work folders in the temp folder (tests/master gives each test its own)."""
    return {p.name for p in Path(tempfile.gettempdir()).glob("master-*")}
