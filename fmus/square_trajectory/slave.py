"""The co-simulation slave ``SquareTrajectory``: MODEL.md §2's reference as outputs of time."""

from ..shared.fmi_slave_support import SlaveLogic
from .square import SquareParameters, SquarePath

_OUTPUTS = {
    "x_ref": ("m", "Reference x of the end effector"),
    "y_ref": ("m", "Reference y of the end effector"),
    "vx_ref": ("m/s", "Reference x velocity"),
    "vy_ref": ("m/s", "Reference y velocity"),
    "ax_ref": ("m/s2", "Reference x acceleration"),
    "ay_ref": ("m/s2", "Reference y acceleration"),
}


class SquareTrajectory(SlaveLogic):
    """The 12.6 m square of Green & Sasiadek, traced with a quintic time law."""

    description = ("Square end-effector reference, counter-clockwise from the lower-right corner, "
                   "quintic time law with rest at the corners")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameter_group(SquareParameters)
        self.add_outputs(_OUTPUTS, depends_on=())

    def build_core(self):
        params, = self.parameter_groups((SquareParameters,))
        return SquarePath(params)

    def core_outputs(self):
        return self._core.at(self.time)

    def core_step(self, current_time, step_size):
        """Nothing to integrate: the outputs are functions of the time reached."""
