"""The FMUs' sources: one subpackage per FMU, and ``shared`` for what several FMUs use.

Every module here imports its siblings relatively, so that ``cosim build`` can bundle a
subtree of this package into an FMU under a private package name of that build.
"""
