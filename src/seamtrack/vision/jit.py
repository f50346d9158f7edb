"""The one way the vision compiles a kernel: numba's ``njit``, typed for mypy.

A kernel is a pure function over arrays and numbers (no Python objects), small,
in the module of the stage it serves (``*_kernels``). It is compiled in nopython
mode with numpy's error model (a float division by zero gives inf or NaN, as it
does in numpy, rather than raising) and cached: the first call in a fresh
checkout compiles it (about a second a kernel, written to ``__pycache__``), and
later processes load the machine code from there.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

from numba import njit

__all__ = ["kernel"]

F = TypeVar("F", bound=Callable[..., Any])


def kernel(fn: F) -> F:
    """``fn`` compiled (``numba.njit(cache=True, error_model="numpy")``), with its own signature."""
    return cast(F, njit(cache=True, error_model="numpy")(fn))
