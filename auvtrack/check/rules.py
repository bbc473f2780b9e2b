"""The severity and the rule of each kind of finding of ``auvtrack check``, by FMI version
(docs/compliance.md, "Severity", quotes the text each rests on).

``ERROR``: the FMU breaks a "shall"/"must" of its standard, named by section (FMI 2.0: the
numbers of the FMI 2.0.x document; FMI 3.0: the section's title; FMI 1.0: the document and
the function). ``WARNING``: good practice or a host's expectation, not a rule (the text says
so). ``severity_of`` gives them for a kind of finding, ``fmpy_rules`` for the problems
``fmpy.validation`` reports.
"""
from __future__ import annotations

import re

from auvtrack.check.report import ERROR, WARNING

STATUS = {"1.0": "FMI 1.0 (fmiStatus: every function returns a status)",
          "2.0": "FMI 2.0 §2.1.3 Status Returned by Functions (every function returns an "
                 "fmi2Status)",
          "3.0": "FMI 3.0 'Status Returned by Functions' (every function returns an "
                 "fmi3Status)"}
SEQUENCE = {"1.0": "FMI 1.0: each call made as its calling sequence allows, from the model "
                   "description's start values",
            "2.0": "FMI 2.0 §4.2.4 / §3.2.3 state machines: each call was allowed in its "
                   "state, from the start values",
            "3.0": "FMI 3.0 state machines: each call was allowed in its state, from the "
                   "start values"}
STATE = {"2.0": "FMI 2.0 §2.1.8: fmi2SetFMUstate copies the content of the previously "
                "copied FMUstate back and uses it as actual new FMU state",
         "3.0": "FMI 3.0 'Getting and Setting the Complete FMU State': fmi3SetFMUState "
                "uses the copied FMU state as the actual new FMU state"}
RESET = {"1.0": "FMI 1.0 for Co-Simulation 3.3: fmiResetSlave resets the slave to the state "
                "after instantiation",
         "2.0": "FMI 2.0 §2.1.6: after fmi2Reset the FMU goes into the same state as if "
                "fmi2Instantiate had been called",
         "3.0": "FMI 3.0 fmi3Reset: the FMU goes into the same state as if newly "
                "instantiated"}
INSTANCES = {"1.0": "FMI 1.0: several instances of one FMU unless "
                    "canBeInstantiatedOnlyOncePerProcess (CS 1.0 Capabilities)",
             "2.0": "FMI 2.0 §2.1.5 and §4.3.1/§3.3.1: several instances of one FMU, each "
                    "its own, unless canBeInstantiatedOnlyOncePerProcess",
             "3.0": "FMI 3.0 'Creation, Destruction and Logging of FMU Instances': "
                    "instances are independent unless canBeInstantiatedOnlyOncePerProcess"}
LOGGING_OFF = {"1.0": "FMI 1.0 fmiInstantiate: loggingOn may be fmiFalse",
               "2.0": "FMI 2.0 §2.1.5 fmi2Instantiate: loggingOn may be fmi2False",
               "3.0": "FMI 3.0 fmi3Instantiate*: loggingOn may be fmi3False"}
CHATTER = {"1.0": (WARNING, "not a rule of FMI 1.0 (loggingOn=false switches debug logging "
                            "off; hosts expect silence)"),
           "2.0": (WARNING, "not a rule of FMI 2.0 (§2.1.5: loggingOn=false switches debug "
                            "logging off; hosts expect silence)"),
           "3.0": (ERROR, "FMI 3.0 'Status Returned by Functions and Logging Mechanism': with "
                          "loggingOn false the FMU must not call logMessage, except for "
                          "fmi3Error and fmi3Fatal")}
_NO_RULE = "not a rule of the standard: "
KINDS = {
    "crash": STATUS, "status": STATUS, "call": SEQUENCE,
    "state": STATE, "reset": RESET, "two instances": INSTANCES, "logging off": LOGGING_OFF,
    "non-finite": _NO_RULE + "FMI does not forbid NaN or infinite values; hosts expect "
                  "finite ones",
    "agreement": _NO_RULE + "a host expects the same results from the same calls "
                 "(here: fmpy.simulate_fmu's)",
    "events": _NO_RULE + "a host expects the event iteration to end",
    "exit": _NO_RULE + "a host expects its process to unload the FMU and exit normally",
    "C host": _NO_RULE + "a host that is not Python, with an empty environment, expects "
              "the FMU to run (FMI 2.0 §2.3 recommends binaries that need nothing else)",
    "self-contained": _NO_RULE + "FMI 2.0 §2.3 and FMI 3.0 'FMU Distribution' recommend "
                      "an FMU that needs nothing but its own files",
    "no unit": _NO_RULE + "FMI does not require units",
    "contract": "the role's interface contract (fmus/contract.py, docs/interface.md)",
    "not confirmed": _NO_RULE + "a second, independent way of making the same calls did "
                     "not reproduce it",
    "load": _NO_RULE + "an FMU may need libraries beside the C library (FMI 2.0 §2.3 "
            "recommends shipping them in binaries/); this machine lacks one, so nothing ran",
    "internal": "not a finding about the FMU: auvtrack check's own error (please report it)",
    "no binary": _NO_RULE + "an FMU may ship binaries for any platforms; nothing runs "
                 "here without binaries/linux64 (FMI 3.0: x86_64-linux)",
}
ERRORS = {"crash", "status", "call", "state", "reset", "two instances", "logging off", "contract"}
UNITS = {"1.0": "FMI 1.0 'Definition of Units': a variable's unit is one of UnitDefinitions",
         "2.0": "FMI 2.0 §2.2.2 / §2.2.7: unit, the name of a Unit of UnitDefinitions",
         "3.0": "FMI 3.0 'Definition of Units': unit, the name of a Unit of UnitDefinitions"}
DISPLAY_UNITS = {"2.0": "FMI 2.0 §2.2.7: it is an error if displayUnit is defined but unit "
                       "is not (a displayUnit that is no DisplayUnit of the unit is ignored)",
                 "3.0": "FMI 3.0 'Variable Types': displayUnit refers to a DisplayUnit that "
                        "must exist under the Unit of unit; with displayUnit a unit must be "
                        "defined"}
XSD = {"1.0": "FMI 1.0: modelDescription.xml conforms to fmiModelDescription.xsd",
       "2.0": "FMI 2.0 §2.2: modelDescription.xml conforms to fmi2ModelDescription.xsd",
       "3.0": "FMI 3.0 'FMI Description Schema': modelDescription.xml conforms to "
              "fmi3ModelDescription.xsd"}
DESCRIPTION = {"1.0": "FMI 1.0: an FMU is a zip archive with modelDescription.xml",
               "2.0": "FMI 2.0 §2.3: an FMU is a zip archive with modelDescription.xml",
               "3.0": "FMI 3.0 'FMU Distribution': an FMU is a zip archive with "
                      "modelDescription.xml"}


def severity_of(kind: str, version: str | None) -> tuple[str, str]:
    """(severity, rule) of a finding of ``kind`` in an FMU of FMI ``version``."""
    version = version or "2.0"
    if kind == "chatter":
        return CHATTER[version]
    rule = KINDS[kind]
    if isinstance(rule, dict):
        rule = rule.get(version) or rule["2.0"]
    return (ERROR if kind in ERRORS else WARNING), rule


# fmpy.validation's problems: (pattern, {version: rule}); every one is an "error" (each
# restates a "shall"/"must" of the standard); an unknown one too, naming the schema section
_SECTIONS = {
    "variables": {"1.0": "FMI 1.0 'Definition of Model Variables'",
                  "2.0": "FMI 2.0 §2.2.7 Definition of Model Variables",
                  "3.0": "FMI 3.0 'Definition of Model Variables'"},
    "structure": {"1.0": "FMI 1.0 (no ModelStructure)",
                  "2.0": "FMI 2.0 §2.2.8 Definition of the Model Structure",
                  "3.0": "FMI 3.0 'Definition of the Model Structure'"},
    "naming": {"1.0": "FMI 1.0 'Variable Naming Conventions'",
               "2.0": "FMI 2.0 §2.2.9 Variable Naming Conventions",
               "3.0": "FMI 3.0 'Variable Naming Conventions'"},
    "units": UNITS, "schema": XSD,
    "zip": {v: f"{DESCRIPTION[v]} (ZIP APPNOTE 4.4.17: forward slashes)" for v in DESCRIPTION},
}
_FMPY = [
    (r"InitialUnknowns", "structure", "InitialUnknowns: this list consists of all outputs "
     "with initial approx or calculated, all calculatedParameters, and the states and "
     "derivatives with initial approx or calculated"),
    (r"ModelStructure/Outputs", "structure", "Outputs: exactly all variables with "
     "causality output"),
    (r"dependencies|dependenciesKind|continuous state derivative", "structure", ""),
    (r"unit", "units", ""),
    (r"is not unique|same value reference|independent variable", "variables", ""),
    (r"start value|combination causality|variability|initial=", "variables", ""),
    (r"variable name|illegal .* character", "naming", ""),
    (r"backslash", "zip", ""),
]


def fmpy_rules(problems, version: str | None) -> list[str]:
    """The rules (distinct, in order) the problems of ``fmpy.validation`` restate."""
    version = version or "2.0"
    rules: list[str] = []
    for problem in problems:
        section, text = "schema", ""
        for pattern, where, said in _FMPY:
            if re.search(pattern, problem):
                section, text = where, said
                break
        rule = _SECTIONS[section].get(version) or _SECTIONS[section]["2.0"]
        rule += f": {text}" if text else ""
        if rule not in rules:
            rules.append(rule)
    return rules
