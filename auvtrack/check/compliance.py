"""Compliance check of one FMI 1.0, 2.0 or 3.0 FMU (ours or anyone's), through each of its
interfaces: ``auvtrack check FMU [--role ROLE] [--interface cs|me|both]``.

Checks, in order (docs/compliance.md explains each):

* ``model description``: the archive holds an FMI 1.0, 2.0 or 3.0 modelDescription.xml with
  a co-simulation and/or Model Exchange interface and the binary of each for this platform
  (the other checks need them);
* ``fmpy validation``: ``fmpy.validation.validate_fmu``;
* ``XSD``: modelDescription.xml against FMPy's copy of its version's schema;
* ``units``: a unit is defined in UnitDefinitions; a Real (FMI 3.0: Float32, Float64) without
  a unit is a warning (FMI does not require units), a failure with a role (the contract does);
* ``clocks`` (FMI 3.0 with Clock variables or scheduled execution): one line, not checked;
* per interface (``auvtrack.check.runs``): ``simulation``, ``FMU state``, ``reset``, ``two
  instances``, ``logging off`` and ``exit`` in a child process, ``C host``, and
  ``self-contained`` (``auvtrack.check.selfcontained``: the C host where this machine's
  Pythons are hidden, and the files the FMU opens outside its folder); named with
  " (CS)" or " (ME)" when the report has Model Exchange (a co-simulation-only report keeps
  the plain names);
* ``contract ROLE`` (with a role): the role's inputs and outputs of ``fmus/contract.py`` --
  names, causalities, types and units -- so the FMU can replace ours in that role.

FMI 1.0 and 3.0 FMUs run through the master's adapters (``auvtrack.check.other_versions``);
a check the version lacks is skipped saying why (FMI 1.0: FMU state; FMI 1.0 Model Exchange:
reset); ``C host`` and ``self-contained`` run the C host of the FMU's version
(``auvtrack/check/hosts/fmi1_host.c``, ``fmi2_host.c``, ``fmi3_host.c``).
"""
from __future__ import annotations

import difflib
import zipfile
from pathlib import Path

import fmpy
from lxml import etree

from auvtrack.check.fmu_instance import NAMES, binary_of, default_step, interface_of
from auvtrack.check.report import (ERROR, FAIL, PASS, SKIP, WARNING, Report,  # noqa: F401
                                   Result, as_finding, finding, listing)
from auvtrack.check.rules import (DESCRIPTION, DISPLAY_UNITS, UNITS, XSD as XSD_RULES, fmpy_rules,
                                   severity_of)
from auvtrack.check.runs import (C_HOST, DYNAMIC, EXIT, check_c_host, host_options,
                                 run_probe)
from auvtrack.check.selfcontained import NAME as SELF_CONTAINED
from auvtrack.check.selfcontained import check_self_contained
from fmus.contract import ROLES

# FMPy's copies of the standards' schemas (BSD licence of the Modelica Association, in each file)
SCHEMA = Path(fmpy.__file__).parent / "schema"
XSDS = {"1.0": SCHEMA / "fmi1" / "fmiModelDescription.xsd",
        "2.0": SCHEMA / "fmi2" / "fmi2ModelDescription.xsd",
        "3.0": SCHEMA / "fmi3" / "fmi3ModelDescription.xsd"}
XSD = XSDS["2.0"]   # FMI 2.0's (our FMUs')
REALS = ("Real", "Float32", "Float64")   # FMI 1.0 and 2.0's Real, FMI 3.0's floats
# the FMI 3.0 types a contract's FMI 2.0 type may have (the values convert exactly)
FMI3_TYPES = {"Real": ("Float64",), "Integer": ("Int32", "Int64"), "Boolean": ("Boolean",),
              "String": ("String",)}
CLOCKS = "clocks"
XSD_CHECK = "XSD"
INTERFACE_CHOICES = ("cs", "me", "both")
SUFFIX = {"cs": " (CS)", "me": " (ME)"}


class CheckError(Exception):
    """The FMU cannot be checked at all (a user error: missing file, not an FMU archive)."""


def read_model_description_xml(path: Path) -> bytes:
    if path.is_dir():
        raise CheckError(f"{path}: is a folder, not an .fmu file (check the FMU archive)")
    if not path.is_file():
        raise CheckError(f"{path}: no such file")
    try:
        with zipfile.ZipFile(path) as zf:
            return zf.read("modelDescription.xml")
    except OSError as e:  # unreadable (permissions)
        raise CheckError(f"{path}: cannot read: {e.strerror or e}") from None
    except zipfile.BadZipFile:
        raise CheckError(f"{path}: not an FMU (not a zip archive)") from None
    except KeyError:
        raise CheckError(f"{path}: not an FMU (no modelDescription.xml in the archive)") from None


def fmi_version(xml: bytes) -> str | None:
    """The root's fmiVersion attribute (None when the XML cannot be parsed)."""
    parser = etree.XMLParser(resolve_entities=False, no_network=True)
    try:
        return etree.fromstring(xml, parser).get("fmiVersion")
    except etree.XMLSyntaxError:
        return None




def interfaces_of(md) -> list[str]:
    """The interfaces the model description declares: "cs", "me"."""
    return [i for i in ("cs", "me") if interface_of(md, i) is not None]


# --- ModelStructure's references to the variables -------------------------------------
# Read from the XML before fmpy reads it: fmpy turns an FMI 2.0 ``index="0"`` into the last
# variable (Python's ``[-1]``), and an index or FMI 3.0 value reference that names no
# variable ends its reading with a bare ``list index out of range`` or ``KeyError``.
# FMI 2.0 §2.2.8: each ``Unknown`` of ``ModelStructure`` names a variable by ``index``, its
# 1-based position in ``ModelVariables``; ``dependencies`` lists such indices. FMI 3.0
# 'Model Structure': each element names a variable by ``valueReference``, and
# ``dependencies`` lists value references; 'Variables': value references are unique.

REFERENCE_RULES = {"2.0": "FMI 2.0 §2.2.8: ModelStructure's index and dependencies are 1-based "
                "positions in ModelVariables",
         "3.0": "FMI 3.0 'Model Structure', 'Variables': ModelStructure's valueReference and "
                "dependencies name variables; value references are unique"}


def reference_problems(xml: bytes) -> list[str]:
    """What the ModelStructure of an FMI 2.0 or 3.0 ``modelDescription.xml`` refers to that
    is not there (each naming the element and its line), and FMI 3.0 value references
    given twice; [] for other versions and for XML that does not parse (the schema check
    reports it)."""
    try:
        root = etree.fromstring(xml, etree.XMLParser(resolve_entities=False, no_network=True))
    except etree.XMLSyntaxError:
        return []
    version = root.get("fmiVersion", "")
    structure = root.find("ModelStructure")
    if version == "2.0":
        variables = root.find("ModelVariables")
        count = 0 if variables is None else len(variables.findall("ScalarVariable"))
        return _unresolved(structure, "index", lambda i: 1 <= i <= count, f"not 1 .. {count}")
    if version.startswith("3."):
        variables = root.find("ModelVariables")
        known: dict[int, int] = {}
        problems = []
        for v in (() if variables is None else variables):
            if not isinstance(v.tag, str) or v.get("valueReference") is None:
                continue
            try:
                vr = int(v.get("valueReference"))
            except ValueError:
                continue  # the schema check reports it
            if vr in known:
                problems.append(f"<{v.tag} name=\"{v.get('name')}\"> (line {v.sourceline}): "
                                f"valueReference {vr} is already that of the variable at "
                                f"line {known[vr]}")
            known.setdefault(vr, v.sourceline)
        return problems + _unresolved(structure, "valueReference", known.__contains__,
                                      "no variable has it")
    return []


def _unresolved(structure, attribute: str, exists, why: str) -> list[str]:
    """The references of ``structure``'s elements (``attribute`` and ``dependencies``)
    that ``exists`` refuses."""
    problems = []
    for element in (() if structure is None else structure.iter()):
        if not isinstance(element.tag, str) or element is structure:
            continue
        where = f"<{element.tag}> (line {element.sourceline})"
        refs = [(attribute, element.get(attribute))] + [
            ("dependencies", d) for d in (element.get("dependencies") or "").split()]
        for name, text in refs:
            if text is None:
                continue
            try:
                ok = exists(int(text))
            except ValueError:
                continue  # not a number: the schema check reports it
            if not ok:
                problems.append(f"{where}: {name} {text}: {why}")
    return problems


def check_model_description(path: Path, role: str | None = None):
    """(Result, model description or None, whether it can run here): FMI 1.0, 2.0 or 3.0,
    an interface, each one's binary (none for this platform: a warning, an error with a
    role; the model description is still returned for the checks that do not run it), and
    ModelStructure's references to the variables (``reference_problems``)."""
    name = "model description"
    xml = read_model_description_xml(path)
    unresolved = reference_problems(xml)
    version = fmi_version(xml)
    version = "3.0" if version and version.startswith("3.") else version
    try:
        md = fmpy.read_model_description(str(path), validate=False)
    except Exception as e:  # noqa: BLE001 - anything fmpy cannot read is reported
        md, result, runnable = None, finding(name, f"cannot be read: {e}", ERROR, DESCRIPTION.get(
            version, DESCRIPTION["2.0"])), False
    else:
        result, md, runnable = _read_description(path, md, role, name)
    if unresolved:  # fmpy may have read it (index 0 as the last variable): the later checks run
        result = finding(name, f"bad references to variables: {listing(unresolved, 5)}", ERROR,
                         REFERENCE_RULES[version])
    return result, md, runnable


def _read_description(path: Path, md, role: str | None, name: str):
    """``check_model_description`` of a model description fmpy has read."""
    if md.fmiVersion not in XSDS:
        return finding(name, f"fmiVersion is {md.fmiVersion!r}, not '1.0', '2.0' or '3.0'",
                       ERROR, "FMI 1.0, 2.0, 3.0: fmiVersion is \"1.0\", \"2.0\" or "
                       "\"3.0\""), None, False
    present = interfaces_of(md)
    if not present:
        if getattr(md, "scheduledExecution", None) is not None:
            return Result(name, PASS, f"FMI 3.0 scheduled execution only, model "
                          f"{md.modelName}, {len(md.modelVariables)} variables"), md, True
        return finding(name, "neither <CoSimulation> nor <ModelExchange>: no interface to "
                       "check", ERROR, f"FMI {md.fmiVersion}: an FMU has at least one "
                       "interface"), None, False
    binaries = sorted({binary_of(md, i) for i in present})
    with zipfile.ZipFile(path) as zf:
        missing = [b for b in binaries if b not in zf.namelist()]
    if missing:
        severity, rule = severity_of("contract" if role else "no binary", md.fmiVersion)
        return finding(name, f"no {', '.join(missing)} in the archive", severity,
                       rule + (" (the role needs an FMU that runs here)" if role else "")), \
            md, False
    kinds = " and ".join(NAMES[i] for i in present)
    return Result(name, PASS, f"FMI {md.fmiVersion} {kinds}, model {md.modelName}, "
                  f"{len(md.modelVariables)} variables, {', '.join(binaries)}"), md, True


def select_interfaces(path: Path, md, asked: str | None) -> list[str]:
    """The interfaces to check: ``asked`` ("cs", "me", "both"), by default all the FMU has;
    ``CheckError`` for one it lacks."""
    present = interfaces_of(md)
    wanted = present if asked is None else ["cs", "me"] if asked == "both" else [asked]
    lacking = [i for i in wanted if i not in present]
    if lacking:
        has = " and ".join(NAMES[i] for i in present) or "neither: FMI 3.0 scheduled execution"
        raise CheckError(f"{path}: --interface {asked}: the FMU has no "
                         f"{' and no '.join(NAMES[i] for i in lacking)} interface (it has "
                         f"{has})")
    return wanted


def fmpy_problems(path: Path) -> list[str]:
    """What ``fmpy.validation.validate_fmu`` checks (backslashes in the archive's paths; the
    schema, and when the XML is valid against it, names, start values, combinations,
    ModelStructure, units), without display units: fmpy reads FMI 2.0's wrongly (an
    undefined display unit is an error for it, "ignored" for FMI 2.0 §2.2.7), and a
    display unit of a variable without a unit, or of an undefined unit, raised a KeyError
    inside it that replaced every problem by the bare key ("None", "'m'"); ``check_units``
    checks display units by each version's text."""
    from fmpy.model_description import ValidationError
    from fmpy.validation import validate_model_description
    with zipfile.ZipFile(path) as zf:
        problems = [f'The file path "{i.orig_filename}" contains a backslash.'
                    for i in zf.filelist if "\\" in i.orig_filename]
    xml = read_model_description_xml(path)
    version = fmi_version(xml)
    schema = XSDS.get("3.0" if version and version.startswith("3.") else version)
    if schema is not None:   # else fmpy's reader says what it cannot read
        parser = etree.XMLParser(resolve_entities=False, no_network=True)
        xsd = etree.XMLSchema(etree.parse(str(schema)))
        if not xsd.validate(etree.fromstring(xml, parser)):
            return problems + [f"{e.level_name} (line {e.line}, column {e.column}): "
                               f"{e.message}" for e in xsd.error_log]
    try:
        md = fmpy.read_model_description(str(path), validate=False)
    except ValidationError as e:
        return problems + e.problems
    except Exception as e:  # noqa: BLE001
        return problems + [str(e)]
    for variable in md.modelVariables:
        variable.displayUnit = None
        for alias in getattr(variable, "aliases", ()):
            alias.displayUnit = None
    return problems + validate_model_description(md, validate_variable_names=True,
                                                 validate_model_structure=True)


def check_fmpy_validation(path: Path, version: str | None = None) -> Result:
    """fmpy's validation (``fmpy_problems``): each problem it finds restates a rule of the
    standard (``auvtrack.check.rules.fmpy_rules``): an error."""
    problems = fmpy_problems(path)
    if problems:
        return finding("fmpy validation", f"{len(problems)} problem(s): {listing(problems, 5)}",
                       ERROR, "; ".join(fmpy_rules(problems, version)))
    return Result("fmpy validation", PASS, "no problems")


def check_xsd(xml: bytes, version: str = "2.0") -> Result:
    """modelDescription.xml against the schema of its FMI version (FMPy's copy)."""
    schema = etree.XMLSchema(etree.parse(str(XSDS[version])))
    parser = etree.XMLParser(resolve_entities=False, no_network=True)
    try:
        doc = etree.fromstring(xml, parser)
    except etree.XMLSyntaxError as e:
        return finding(XSD_CHECK, f"not well-formed XML: {e}", ERROR, XSD_RULES[version])
    against = f"the FMI {version} schema ({XSDS[version].relative_to(SCHEMA.parent.parent)})"
    if schema.validate(doc):
        return Result(XSD_CHECK, PASS, f"modelDescription.xml is valid against {against}")
    errors = [f"line {e.line}: {e.message}" for e in schema.error_log]
    return finding(XSD_CHECK, f"{len(errors)} error(s) against {against}: "
                   f"{listing(errors, 3)}", ERROR, XSD_RULES[version])


def fmi1_units(xml: bytes) -> set[str]:
    """The units an FMI 1.0 model description defines (``<BaseUnit unit=...>`` and its
    ``<DisplayUnitDefinition displayUnit=...>``: fmpy reads neither)."""
    parser = etree.XMLParser(resolve_entities=False, no_network=True)
    root = etree.fromstring(xml, parser)
    return ({u.get("unit") for u in root.iterfind("UnitDefinitions/BaseUnit")}
            | {d.get("displayUnit") for d in root.iterfind(
                "UnitDefinitions/BaseUnit/DisplayUnitDefinition")}) - {None}


def display_unit_problems(md, reals, unit: dict) -> list[str]:
    """The display units the standard rules out (FMI 1.0's are not read): a ``displayUnit``
    (of the variable, else of its declaredType) without a unit (FMI 2.0 §2.2.7: "It is an
    error if displayUnit is defined in element Real, but unit is not"; FMI 3.0: "If
    displayUnit is defined a unit must also be defined"); one that is not a DisplayUnit
    of its (defined) unit only in FMI 3.0 ("referencing to a <DisplayUnit> which must
    exist under <UnitDefinitions><Unit>"): FMI 2.0 says such a displayUnit "is ignored"."""
    if md.fmiVersion not in ("2.0", "3.0"):
        return []
    shown = {u.name: {d.name for d in u.displayUnits} for u in md.unitDefinitions}
    problems = []
    for v in reals:
        display = v.displayUnit or getattr(v.declaredType, "displayUnit", None)
        if not display:
            continue
        if not unit[v.name]:
            problems.append(f"{v.name} (displayUnit '{display}' without a unit)")
        elif (md.fmiVersion == "3.0" and unit[v.name] in shown
              and display not in shown[unit[v.name]]):
            problems.append(f"{v.name} (displayUnit '{display}' is no DisplayUnit of "
                            f"'{unit[v.name]}')")
    return problems


def check_units(md, required: bool = False, xml: bytes | None = None) -> Result:
    """Units in UnitDefinitions; a Real (FMI 3.0: Float32, Float64) without one fails only
    when ``required`` (a role)."""
    defined = {u.name for u in md.unitDefinitions}
    if md.fmiVersion == "1.0" and xml is not None:
        defined |= fmi1_units(xml)
    reals = [v for v in md.modelVariables if v.type in REALS]
    unit = {v.name: v.unit or getattr(v.declaredType, "unit", None) for v in reals}
    missing = [name for name, u in unit.items() if not u]
    undefined = sorted({f"{name} ({u})" for name, u in unit.items() if u and u not in defined})
    displays = display_unit_problems(md, reals, unit)
    kind = "Float32/Float64" if md.fmiVersion == "3.0" else "Real"
    without = f"{len(missing)} {kind} variable(s) without a unit: {listing(missing)}"
    if undefined or displays:   # an error, whatever else
        said = "; ".join(([f"unit(s) not in UnitDefinitions: {listing(undefined)}"]
                          if undefined else [])
                         + ([f"display unit(s) ruled out: {listing(displays)}"]
                            if displays else []))
        said += (f"; {without}" + (" (the contract requires units)" if required else
                                   " (a warning only)")) if missing else ""
        rules = ([UNITS[md.fmiVersion]] if undefined else []) + \
            ([DISPLAY_UNITS[md.fmiVersion]] if displays else [])
        return finding("units", said, ERROR, "; ".join(rules))
    if missing and required:
        return finding("units", f"{without} (the contract requires units)",
                       *severity_of("contract", md.fmiVersion))
    if missing:
        return finding("units", f"{without} (FMI {md.fmiVersion} does not require units; "
                       "--role does)", *severity_of("no unit", md.fmiVersion))
    return Result("units", PASS, f"all {len(reals)} {kind} variables have units defined in "
                  "UnitDefinitions")


def unit_of(variable) -> str:
    """A variable's unit: its own, else its declaredType's (FMI 2.0 §2.2.7, FMI 3.0: the
    type's attributes are the variable's defaults), else ''."""
    return variable.unit or getattr(variable.declaredType, "unit", None) or ""


def check_contract(md, role_name: str) -> Result:
    """The role's inputs and outputs, as ``fmus/contract.py`` declares them."""
    role = ROLES[role_name]
    name = f"contract {role_name}"
    variables = {v.name: v for v in md.modelVariables}
    problems = []
    for want in role.inputs + role.outputs:
        got = variables.get(want.name)
        if got is None:
            spare = [v.name for v in md.modelVariables  # not a contract name itself
                     if v.causality == want.causality and v.name not in role.variables]
            near = ([n for n in spare if n.lower().startswith(want.name.lower())]
                    or difflib.get_close_matches(want.name, spare, n=1, cutoff=0.5))
            hint = f" (is '{near[0]}' meant?)" if near else ""
            problems.append(f"missing {want.causality} '{want.name}' [{want.type}"
                            f"{', ' + want.unit if want.unit else ''}]{hint}")
            continue
        if got.causality != want.causality:
            problems.append(f"'{want.name}' is {got.causality}, must be {want.causality}")
        allowed = FMI3_TYPES.get(want.type, ()) if md.fmiVersion == "3.0" else (want.type,)
        if got.type not in allowed:
            problems.append(f"'{want.name}' is {got.type}, must be {' or '.join(allowed)}")
        elif want.unit and unit_of(got) != want.unit:
            problems.append(f"'{want.name}' has unit '{unit_of(got)}', must be '{want.unit}'")
    counts = f"{len(role.inputs)} inputs, {len(role.outputs)} outputs"
    if problems:
        return finding(name, f"{len(problems)} problem(s) against fmus/contract.py "
                       f"({counts}): {listing(problems, 12)}",
                       *severity_of("contract", md.fmiVersion))
    return Result(name, PASS, f"{counts} match fmus/contract.py (names, causalities, types, "
                  "units)")


def check_clocks(md) -> Result | None:
    """FMI 3.0's clocks and scheduled execution, when the FMU has them: one line saying they
    are not checked (the master does not run them either)."""
    if md.fmiVersion != "3.0":
        return None
    has = [f"{n} Clock variable(s)" for n in [sum(v.type == "Clock" for v in md.modelVariables)]
           if n]
    has += ["<ScheduledExecution>"] if getattr(md, "scheduledExecution", None) else []
    if not has:
        return None
    return Result(CLOCKS, SKIP, f"the FMU has {' and '.join(has)}: FMI 3.0 clocks and "
                  "scheduled execution are not checked")


def capability(md, xml: bytes, interface: str, name: str) -> bool:
    """Whether the interface declares the capability flag ``name`` true (FMI 1.0
    co-simulation: its ``<Implementation>``'s ``<Capabilities>``, which fmpy does not read;
    needsExecutionTool there: a ``<CoSimulation_Tool>`` implementation)."""
    if md.fmiVersion == "1.0" and interface == "cs":
        root = etree.fromstring(xml, etree.XMLParser(resolve_entities=False, no_network=True))
        if name == "needsExecutionTool":
            return root.find("Implementation/CoSimulation_Tool") is not None
        found = root.find(".//Implementation//Capabilities")
        return found is not None and found.get(name) in ("true", "1")
    return bool(getattr(interface_of(md, interface), name, False))


def check_interface(report: Report, path: Path, md, interface: str, steps: int,
                    timeout: float, xml: bytes = b"") -> None:
    """The dynamic checks, ``exit``, ``C host`` and ``self-contained`` through one
    interface, as its capability flags allow: with canBeInstantiatedOnlyOncePerProcess one
    process per instance; with needsExecutionTool no ``self-contained`` (the FMU says it
    needs a tool)."""
    suffix = SUFFIX[interface] if "me" in report.interfaces else ""
    version = md.fmiVersion
    only_once = bool(xml) and capability(md, xml, interface,
                                         "canBeInstantiatedOnlyOncePerProcess")
    dynamic, taken = run_probe(path, steps, timeout, interface, suffix, version, only_once)
    report.results += dynamic
    ran = steps if taken is None else taken
    host = check_c_host(path, md, ran, default_step(md), timeout,
                        asked_to_stop=taken is not None and taken < steps,
                        interface=interface, suffix=suffix)
    report.results.append(as_finding(host, *severity_of(C_HOST, version)))
    if xml and capability(md, xml, interface, "needsExecutionTool"):
        report.results.append(Result(SELF_CONTAINED + suffix, SKIP, "needsExecutionTool is "
                                     "declared: the FMU says it needs its tool"))
        return
    options, _, _ = host_options(md, ran, default_step(md), interface)
    contained = check_self_contained(path, options, timeout, suffix, version)
    report.results.append(as_finding(contained, *severity_of(SELF_CONTAINED, version)))


def check_fmu(path, role: str | None = None, steps: int = 10, timeout: float = 120.0,
              interface: str | None = None, strict: bool = False) -> Report:
    """Run every check on the FMU at ``path`` through ``interface`` ("cs", "me", "both"; by
    default each one it has); ``CheckError`` if it is not an FMU at all or lacks the
    interface asked for. ``strict``: warnings fail the report too."""
    path = Path(path)
    if role is not None and role not in ROLES:
        raise CheckError(f"unknown role '{role}' (one of {', '.join(ROLES)})")
    if interface is not None and interface not in INTERFACE_CHOICES:
        raise CheckError(f"unknown interface '{interface}' (one of "
                         f"{', '.join(INTERFACE_CHOICES)})")
    xml = read_model_description_xml(path)
    report = Report(str(path), role, strict=strict)
    result, md, runnable = check_model_description(path, role)
    report.results.append(result)
    if md is None:
        later = ["fmpy validation", XSD_CHECK, "units", *DYNAMIC, EXIT, C_HOST,
                 SELF_CONTAINED]
        later += [f"contract {role}"] if role else []
        report.results += [Result(n, SKIP, "needs a readable FMI 1.0, 2.0 or 3.0 model "
                                  "description") for n in later]
        return report
    report.version = md.fmiVersion
    report.interfaces = select_interfaces(path, md, interface)
    report.results += [check_fmpy_validation(path, md.fmiVersion),
                       check_xsd(xml, md.fmiVersion),
                       check_units(md, required=role is not None, xml=xml)]
    clocks = check_clocks(md)
    report.results += [clocks] if clocks else []
    for each in report.interfaces if runnable else ():
        check_interface(report, path, md, each, steps, timeout, xml)
    if not runnable:  # the model description's checks ran; these need the binary
        report.results += [Result(n, SKIP, "needs a binary for this platform")
                           for n in (*DYNAMIC, EXIT, C_HOST, SELF_CONTAINED)]
    if role:
        report.results.append(check_contract(md, role))
    return report
