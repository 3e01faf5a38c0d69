"""The former path of :mod:`linefollow.adapters.sb3`,
until the shims go (a ``DeprecationWarning`` says when)."""

from .._deprecated import moved

__getattr__ = moved(__name__, __spec__)
