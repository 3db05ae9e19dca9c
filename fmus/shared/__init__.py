"""Packages shared by several FMUs; each FMU bundles a copy of the ones it uses."""
