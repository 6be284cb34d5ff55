"""ROS parameters declared from the one Config (descriptions, ranges, choices) and validated.

A node declares the config keys it uses; values come from ``--params-file`` / ``-p`` overrides,
and a given name that looks like a config key but is none (a typo) stops the node with the reason.
Start-up values and every later ``ros2 param set`` are validated by building a new Config: an
invalid value is refused with the config's reason and never applied. Keys the node cannot change
while running are read-only, and so, in effect, is rclpy's own ``use_sim_time``.
"""
import difflib

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult

from ..core.config import ROS_NODE_KEYS, Config, field_specs


# Switching a running node to the wall clock would move the step it stamps or restarts from.
SIM_TIME_FIXED = ('use_sim_time cannot change while the node runs: every node of the graph follows '
                  "the simulator's /clock (set it at start, e.g. in the parameters file)")


class StartupError(Exception):
    """A node cannot start with the given parameters; the message says why."""


def _descriptor(key, spec, writable):
    kind, _, desc, (lo, hi), choices = spec
    descriptor = ParameterDescriptor(name=key, description=desc, read_only=not writable)
    if choices:
        descriptor.additional_constraints = 'one of: ' + ', '.join(choices)
    if kind is float and lo is not None:
        descriptor.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi))]
    if kind is int and lo is not None:
        descriptor.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    return descriptor


def unknown_overrides(names):
    """Parameter names given at start that look like config keys but are none (a key of one of the
    config's sections, or close to a key): typos, which rclpy would silently ignore. Other names
    (``use_sim_time``, ``qos_overrides.*``, another package's) are left alone. Returns
    ``{name: closest key or None}``."""
    specs = field_specs()
    sections = {key.split('.')[0] for key in specs if '.' in key}
    unknown = {}
    for name in sorted(names):
        if name in specs or name in ROS_NODE_KEYS:
            continue
        close = difflib.get_close_matches(name, specs, n=1, cutoff=0.8)
        if close or name.split('.')[0] in sections:
            unknown[name] = close[0] if close else None
    return unknown


def select_keys(prefixes):
    """Config keys equal to or below any of ``prefixes`` (``'hormone.'`` or ``'mechanism'``)."""
    return [k for k in field_specs() if any(k == p or (p.endswith('.') and k.startswith(p)) for p in prefixes)]


class ConfigParameters:
    """The node's share of the Config as ROS parameters; ``config`` is always a valid Config.

    ``on_change(new_config, changed_keys)`` is called after an accepted runtime change.
    """

    def __init__(self, node, prefixes, writable=(), on_change=None):
        self.node, self.on_change = node, on_change
        unknown = unknown_overrides(getattr(node, '_parameter_overrides', {}))  # (rclpy keeps them there)
        if unknown:
            names = ', '.join(name + (f' (did you mean {key}?)' if key else '') for name, key in unknown.items())
            raise StartupError(f'unknown parameter(s) {names}: not keys of the package config (config/hexapod.yaml)')
        self.keys = select_keys(prefixes)
        specs = field_specs()
        values = {}
        for key in self.keys:
            try:
                param = node.declare_parameter(key, specs[key][1], _descriptor(key, specs[key], key in writable))
            except Exception as exc:  # rclpy raises several exception types for bad overrides
                raise StartupError(f'parameter {key}: {exc}') from None
            values[key] = param.value
        try:
            self.config = Config().replace(values)
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        node.add_on_set_parameters_callback(self._on_set)

    def _on_set(self, params):
        if any(p.name == 'use_sim_time' for p in params):
            return SetParametersResult(successful=False, reason=SIM_TIME_FIXED)
        changes = {p.name: p.value for p in params if p.name in self.keys}
        if not changes:
            return SetParametersResult(successful=True)
        try:
            config = self.config.replace(changes)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.config = config
        if self.on_change is not None:
            self.on_change(config, set(changes))
        return SetParametersResult(successful=True)
