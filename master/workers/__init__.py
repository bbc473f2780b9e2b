"""FMU instances in worker processes (``remote``: the master's proxy, the worker's
server, their shared memory), the judgement whether a worker pays for itself
(``handover``), and child processes watched and stopped without Popen's lock
(``children``).

May use ``master.fmi`` and ``master.errors``, never the run (``master.run``): a worker
holds one FMU and knows nothing of the system around it.
"""
