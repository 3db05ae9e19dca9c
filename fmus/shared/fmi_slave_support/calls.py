"""The calls pythonfmu and pythonfmu3 name alike, mapped onto :mod:`.logic` once for both
wrappers (each wrapper lists this class before its pythonfmu base, so these win)."""

from .logic import SlaveLogic


class CommonCalls:
    """Boolean and String values, initialisation, termination and the FMU state."""

    def get_boolean(self, vrs):
        return self._get_safely(vrs, bool)

    def get_string(self, vrs):
        return self._get_safely(vrs, str)

    def set_boolean(self, vrs, values):
        self._set_safely(vrs, values, bool)

    def set_string(self, vrs, values):
        self._set_safely(vrs, values, str)

    def enter_initialization_mode(self):
        self._enter_initialisation()

    def exit_initialization_mode(self):
        self._exit_initialisation()

    def terminate(self):
        self._terminate()

    def _get_fmu_state(self):
        return self._snapshot()

    def _set_fmu_state(self, state):
        self._restore(state)

    # the pythonfmus call these two on the class
    _fmu_state_to_bytes = staticmethod(SlaveLogic.encode_state)
    _fmu_state_from_bytes = staticmethod(SlaveLogic.decode_state)
