"""Self-contained FMUs: the build's CPython runtime, made relocatable, carried inside each
FMU (docs/design.md, "Self-contained FMUs"). One runtime is laid out per build; each FMU
carries its core and the packages that FMU imports.

* ``trace``: what an instance really imports and maps (``trace_host.c``, a C host)
* ``collect``: the build's files those traces need (stdlib, lib-dynload, site-packages,
  the non-glibc shared libraries they link)
* ``elf``: SONAMEs, DT_NEEDED and glibc symbol versions (pyelftools)
* ``relocate``: strip, RUNPATH (patchelf), the build's prefix scrubbed from libpython
* ``layout``: the runtime tree, its digest and the cache of runtimes
* ``pack``: a built FMU made self-contained
* ``archive``: the ZIP writer that copies the runtime's parts into each FMU, and the mode
  every FMU member is stored with (``file_mode``: readable by every user)
* ``bytecode``: hash-based .pyc of the Python an FMU carries (every FMU, tool-coupled too)

Uses ``fmus.compiler`` and ``fmus.python_config`` only (no master, no auvtrack).
"""
