"""Green & Sasiadek's flexible-robot control system as FMI co-simulation FMUs, and its master.

The Python API (the ``cosim`` command is a layer over it)::

    import flexible_robot_cosim as cosim

    cosim.build("build")                          # the FMUs (FMI 2.0 and 3.0) and the SSPs
    result = cosim.run("fls-lqg-ekf", stop_time=10.0)
    result.signals["plant.x_tip"], result.units["plant.x_tip"], result.metrics["rms_tracking_error"]

:func:`build`, :func:`scenarios`, :func:`run`, :func:`run_all`, :func:`sweep`, :func:`study`,
:func:`tune` and :func:`tune_study` write nothing unless given ``out`` (``tune_study`` writes
its ``out``, ``tune`` without one works in a temporary folder) and show no progress bar
unless asked; they return a :class:`RunResult` (or a list of them), a :class:`SweepResult` or
a :class:`TuneResult`, and raise the errors below
(:class:`ConfigurationError` for bad input, before any step; :class:`OpenInputsWarning` is a
warning).  Importing this package
imports neither numpy, scipy, matplotlib nor dask: each call imports what it needs.

The repository's folders are its subpackages: ``flexible_robot_cosim.orchestrator`` (the
master), ``.fmus`` (the FMUs' sources) and ``.ssp`` (the system structure and scenarios).
"""

from .orchestrator import __version__
from .orchestrator.api import build, run, run_all, scenarios, study, sweep, tune, tune_study
from .orchestrator.errors import (AlgebraicLoopError, ConfigurationError, CosimError,
                                  FmuCallError, FmuDiscard, FmuFailure, OpenInputsWarning,
                                  ParametersRefused)
from .orchestrator.results import RunResult, SweepResult, TuneResult

__all__ = ["__version__", "build", "scenarios", "run", "run_all", "sweep", "study", "tune",
           "tune_study", "RunResult", "SweepResult", "TuneResult", "CosimError", "ConfigurationError", "FmuCallError",
           "FmuDiscard", "FmuFailure", "ParametersRefused", "AlgebraicLoopError",
           "OpenInputsWarning"]
