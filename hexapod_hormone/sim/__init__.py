"""Simulation layer: the PyBullet world and the URDF generator (imports pybullet, numpy, core; never rclpy)."""

__all__ = ['Observation', 'World']


def __getattr__(name):
    """``from hexapod_hormone.sim import World`` without importing pybullet for the URDF generator."""
    if name in __all__:
        from . import world
        return getattr(world, name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
