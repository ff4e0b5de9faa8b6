"""Pins numpy's floating point before any test imports numpy, as the ``chime`` command does, so a run made
by a test is the run ``chime run`` makes."""

from chime_core.portable_simd import pin_numpy_simd

pin_numpy_simd()
