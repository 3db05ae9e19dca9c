"""The child side of ``cosim check``: probes that each run in a process of their own.

``python -m fmu_probes PROBE SPEC_FILE RESULT_FILE`` (:mod:`.__main__`) runs one probe of
:mod:`.contract`, :mod:`.hosting`, :mod:`.model_exchange` or :mod:`.sequences` on an FMU and writes its verdict to RESULT_FILE.  The
checker (:mod:`..isolation`) starts it with this folder's parent as the only addition to
``sys.path``, so its modules import nothing of the project (only the standard library,
numpy, fmpy and hypothesis): the same probes check an FMU in any Python that has fmpy, a
clean room included, and nothing of the checkout can stand in for the code an FMU bundles.
"""

#: The checker's process id, given to each probe it starts: the probe dies with it.
PARENT_VARIABLE = "FMU_CHECK_PARENT"
