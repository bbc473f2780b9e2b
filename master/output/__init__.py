"""What a run leaves behind and how it is read back: the recorder writing results files
(``recorder``), reading them (``results``), output folders one run at a time
(``outdir``), and an SSP described without loading an FMU (``describe``).

May use ``master.run``, ``master.ssp`` and the shared modules at the top of ``master``;
never the stepping itself.
"""
