"""The master: fmpy slaves, the co-simulation algorithms, the execution, scenario runs."""
