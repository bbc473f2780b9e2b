"""One run of a system: its time grid (``experiment``), start values (``parameters``),
connections checked against the FMUs (``coupling``) and resolved to value references and
slots (``wiring``), what is recorded (``selection``), each FMU instance wherever it
lives (``slave``), initialization (``initialization``), the data exchange
(``execution``), the stepping algorithms (``algorithm``) and scheduled events
(``events``).

May use ``master.ssp``, ``master.fmi``, ``master.workers`` and the shared modules at the
top of ``master``; never ``master.output`` (results are written by whoever drives the
run: ``master.simulation``, ``master.session``).
"""
