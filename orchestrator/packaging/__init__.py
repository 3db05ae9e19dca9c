"""Building the FMUs, documenting their variables, exporting them for other tools."""
