"""Observations into torch tensors without ever aliasing the server's shared memory.

``copy=False`` observations are read-only views of a reply the client maps read-only:
``torch.from_numpy`` on them warns, and an in-place op on such a tensor would write to a
read-only mapping (the process would crash). Here the batch goes through exactly one copy, into a
tensor the caller owns (allocated once, optionally in pinned memory for fast transfers to a GPU):
the tensor stays valid and writable whatever the env does next. torch is optional: importing
linefollow never imports it, and these functions name it when it is missing.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import optional_dependency

#: torch dtypes the copy converts to in the same pass (their numpy twins), by name.
_DTYPES = ("uint8", "float16", "float32", "float64")


def _torch() -> Any:
    with optional_dependency("train", "linefollow.tensors"):
        import torch
    return torch


def _layouts(shape: tuple[int, ...]) -> tuple[tuple[int, ...], ...]:
    n, h, w, c = shape
    return ((n, h, w, c), (n, c, h, w), (n, h, w))


def empty_batch(
    observations: Any, dtype: Any = None, pin_memory: bool = False, channels_first: bool = False
) -> Any:
    """A tensor to copy batches of ``observations`` (shape ``(N, H, W, 1)``) into, allocated once:
    ``(N, H, W, 1)``, or ``(N, 1, H, W)`` with ``channels_first``; ``dtype`` defaults to
    ``torch.uint8``. ``pin_memory`` puts it in page-locked memory (needs an accelerator)."""
    torch = _torch()
    n, h, w, c = np.shape(observations)
    shape = (n, c, h, w) if channels_first else (n, h, w, c)
    dtype = torch.uint8 if dtype is None else dtype
    if pin_memory and not torch.cuda.is_available():
        raise ValueError(
            "pin_memory=True needs an accelerator (torch.cuda.is_available() is False): use "
            "pin_memory=False"
        )
    return torch.empty(shape, dtype=dtype, pin_memory=bool(pin_memory))


def copy_batch(observations: np.ndarray, out: Any, scale: float = 1.0) -> Any:
    """Copies ``observations`` (``(N, H, W, 1)`` uint8, a ``copy=False`` view or any array) into
    the CPU tensor ``out`` in one pass, converting to ``out``'s dtype (uint8, float16/32/64) and
    multiplying by ``scale`` (e.g. ``1/255``; float outputs only). ``out`` may be ``(N, H, W, 1)``,
    ``(N, 1, H, W)`` or ``(N, H, W)`` (the same bytes in the same order) and must be contiguous.
    Returns ``out``."""
    torch = _torch()
    obs = np.asarray(observations)
    if not isinstance(out, torch.Tensor):
        raise TypeError(f"out must be a torch.Tensor, got {type(out).__name__}")
    if obs.dtype != np.uint8 or obs.ndim != 4:
        raise ValueError(
            f"observations must be a (N, H, W, 1) uint8 batch, got {obs.dtype} of shape {obs.shape}"
        )
    shape = tuple(out.shape)
    if shape not in _layouts(obs.shape):
        allowed = " or ".join(str(s) for s in _layouts(obs.shape))
        raise ValueError(
            f"out has shape {shape}; for observations of shape {obs.shape} it must be {allowed}"
        )
    if out.device.type != "cpu":
        raise ValueError(
            f"out is on {out.device}: copy into a CPU tensor (pin it for a fast "
            f".to('{out.device}', non_blocking=True))"
        )
    if not out.is_contiguous():
        raise ValueError("out must be contiguous (allocate it with linefollow.tensors.empty_batch)")
    name = str(out.dtype).removeprefix("torch.")
    if name not in _DTYPES:
        raise ValueError(
            f"out has dtype {out.dtype}; allowed: {', '.join('torch.' + d for d in _DTYPES)}"
        )
    if scale != 1.0 and name == "uint8":
        raise ValueError(f"scale={scale} needs a floating-point out (out is torch.uint8)")
    target = out.numpy()  # the tensor's own memory, writable: no warning, no shared-memory alias
    source = obs.reshape(shape)
    if scale == 1.0:
        np.copyto(target, source, casting="unsafe")
    else:
        np.multiply(source, target.dtype.type(scale), out=target, casting="unsafe")
    return out
