"""Run each FMU given on the command line with fmpy.simulate_fmu, one after the other, in
this one process (each extraction folder is deleted when its run ends); print the last x."""
import os
import sys

import fmpy

for path in sys.argv[1:]:
    result = fmpy.simulate_fmu(path, stop_time=1.0, output_interval=0.1)
    print(os.path.basename(path), result[result.dtype.names[1]][-1], flush=True)
