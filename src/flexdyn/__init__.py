"""flexdyn: how link and cylinder elasticity pulls a manipulator off its rigid-body path."""

__version__ = "0.1.0"
