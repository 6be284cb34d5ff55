"""The run record format (one row per control step), shared by the experiment runner and the
ROS recorder so that a graph run and an in-process run write the same CSV columns."""
from .legs import LEGS

STATE_COLUMNS = ('t', 'x', 'y', 'z', 'roll', 'pitch', 'yaw', 'H_C', 'H_G', 'H_R')
LEG_COLUMNS = ('MI', 'contact', 'receptor', 'enabled')
COLUMNS = STATE_COLUMNS + tuple(f'{name}_{leg}' for leg in LEGS for name in LEG_COLUMNS)


def make_row(t, position, rpy, concentration, stimulus, binding, frequency_inputs, contacts, receptors, enabled):
    """One row of :data:`COLUMNS` (receptor and enabled as 0/1)."""
    legs = []
    for i in range(len(LEGS)):
        legs += [float(frequency_inputs[i]), float(contacts[i]), float(bool(receptors[i])), float(bool(enabled[i]))]
    return [float(t), *map(float, position), *map(float, rpy), float(concentration), float(stimulus),
            float(binding), *legs]
