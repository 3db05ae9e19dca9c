"""Building the FMUs, documenting their variables, exporting them for other tools."""

#: The systems a self-contained FMU serves (``cosim build --self-contained --platforms``):
#: x86-64 Linux and x86-64 Windows; both by default, in one file.
PLATFORMS = ("linux", "windows")
