"""The former path of :mod:`linefollow.learn.dagger`,
until the shims go (a ``DeprecationWarning`` says when); ``python -m linefollow.learn.pixel``
stays its command."""

from .._deprecated import moved

__getattr__ = moved(__name__, __spec__)
