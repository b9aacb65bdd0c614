# SPDX-License-Identifier: BSD-3-Clause
"""ndtkit: NDT and EA-NDT HD maps, P2D/D2D-NDT registration and positioning on them.

Point clouds are numpy arrays (``PointCloud.xyz`` is a read-only (N, 3) float32 view of the
cloud's memory); maps are read, built and written as ``MapFile``; ``register`` aligns one scan as
``ndtkit register`` does; ``Drive`` is any drive the command line reads (``open_drive``) or a
simulated one (``simulate``), its scans generated as they are read; ``Localizer`` positions scan
by scan and ``localize`` a whole drive as ``ndtkit localize`` does; ``ape`` and ``rpe`` evaluate.
Errors are ``ndtkit.Error`` subclasses carrying the C++ message (``IoError`` is an ``OSError``;
``FormatError``, ``ConfigError`` and ``InvalidArgument`` are ``ValueError`` s).
"""
from ._ndtkit import *  # noqa: F401,F403
from ._ndtkit import __doc__ as _native_doc  # noqa: F401

__all__ = [n for n in dir() if not n.startswith("_")]
