"""The native layer of our FMUs: a small C binary of ours in front of pythonfmu's.

Every FMU of ``cosim build`` has it, lean or self-contained: ``binaries/<platform>/<id>.so``
is the layer (:file:`layer.c`, with the forwarders of :mod:`.forwarders`),
``<id>_pythonfmu.so`` is pythonfmu's binary, and ``flexible_robot_rendezvous.so`` the
library through which every layer in a process shares one lock and one interpreter
(:file:`rendezvous.c`).  The layer makes pythonfmu's binary behave as real hosts need: every
resource-location form, concurrent instantiation from several threads, thread states freed
with their threads, a logged message instead of a crash.  A self-contained FMU's layer also
starts the Python it carries (:file:`bundled_python.c`, :mod:`..self_contained`); a lean
FMU's runs in the importer's Python.  Building it needs gcc (Debian: ``apt-get install gcc``).
The same sources compile for Windows with mingw-w64 (:file:`system.h` holds what the two
systems do differently; :file:`bundled_python_windows.c` starts the embeddable CPython):
``<id>.dll``, ``<id>_pythonfmu.dll`` and ``flexible_robot_rendezvous.dll`` in
``binaries/win64`` (``x86_64-windows``) of a self-contained FMU built for Windows too.
"""

from .build import (LINUX_PLATFORMS, WINDOWS_PLATFORMS, RENDEZVOUS_FILE, add_layer,
                    compile_layer, original_binary)

__all__ = ["LINUX_PLATFORMS", "WINDOWS_PLATFORMS", "RENDEZVOUS_FILE", "add_layer",
           "compile_layer", "original_binary"]
