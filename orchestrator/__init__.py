"""fmpy-based master for the flexible-robot co-simulation: build, run, record, report."""

__version__ = "0.1.0"
