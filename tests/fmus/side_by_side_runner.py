"""Load several FMUs into this one process, in the order given, and step them together:
python side_by_side_runner.py FMU... -> one JSON line {label: {output: value}} after 10 steps
of 0.1 s. Used by test_side_by_side.py to run FMUs of different builds and vendors at once."""
import json
import sys
import tempfile

from auvtrack.check.fmu_probe import Instance, open_fmu, outputs_of

instances = []
work = tempfile.TemporaryDirectory(prefix="side_by_side_")   # removed at exit
for i, path in enumerate(sys.argv[1:]):
    md, folder = open_fmu(path, f"{work.name}/{i}")
    inst = Instance(folder, md, f"fmu{i}")
    call = inst.initialize()
    assert call.status == 0, str(call)
    instances.append((f"{i}:{md.modelName}", inst, outputs_of(md)))
for k in range(10):
    for _, inst, _ in instances:
        call = inst.call("doStep", k * 0.1, 0.1)
        assert call.status == 0, str(call)
print(json.dumps({label: inst.get(names) for label, inst, names in instances}))
