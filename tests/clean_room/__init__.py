"""The FMU harness that runs where the project's source is not importable.

``python -m clean_room CHECK SPEC`` (:mod:`.__main__`) runs one check of :mod:`.checks` on a
built FMU; the test process starts it, one process per test, in a throw-away venv that holds
only fmpy, libcosimpy and what the FMUs' ``requirements.txt`` declare
(``tests/clean_room_venv.py``).  Its modules import nothing of the project: only the
standard library, numpy, fmpy and ``fmu_probes``, the probes of ``cosim check``
(``orchestrator/checking/fmu_probes``), copied beside it, which do the same.
"""
