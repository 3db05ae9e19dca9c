"""``cosim check``: the conformance suite as a command, for any FMI 2.0 or 3.0 FMU, co-simulation
or Model Exchange.

- :mod:`.static`: the checks of the archive and model description (fmpy, the XSD,
  fmu-manipulation-toolbox);
- :mod:`.fmu_probes`: the probes, each run in a child process that imports nothing of the
  project (the contract under use and misuse, what real hosts do, Model Exchange through an
  importer's solver, random call sequences);
- :mod:`.isolation`: runs a probe in a child, a crash or a hang becoming a verdict;
- :mod:`.crash_shrinking`: a sequence that crashed, shrunk by replays;
- :mod:`.runner`: the rows of each FMU (:func:`.runner.check_fmus`); :mod:`.report`:
  Markdown and JSON.

Nothing is imported here: ``cosim --help`` reads the hang timeout without fmpy.
"""

#: Seconds without a new journal line after which a probe is killed as hung.
HANG_TIMEOUT = 30.0
