"""softarm: statics of pneumatic soft continuum manipulators (STIFF-FLOP) from Python and NumPy.

The model (constant-curvature kinematics, the exact Rivlin flexure energy of a neo-Hookean
body, braided fluidic chambers, gravity and tip loads, virtual work) is the Rust library
``softarm``; this package binds it with PyO3. Units are SI — m, Pa (gauge), N, N·m, J, rad —
except robot descriptions (unit-suffixed keys such as ``length_mm``) and calls that take
``units="mm"`` for positions.

>>> import numpy as np, softarm
>>> arm = softarm.Arm.builtin("stiff-flop-2016")
>>> tips = np.array([[0.0, 0.021, 0.0], [0.0, 0.049, 0.0]])   # (n_modules, 3), metres
>>> res = arm.inverse_statics(tips)
>>> res.pressures.shape, bool(res.feasible.all())
((2, 3), True)

A batch is an array ``(n_poses, n_modules, 3)``; it is computed in parallel with the GIL
released. The batch methods take ``on_error="raise"`` (the default: the first failing pose
raises ValueError) or ``on_error="nan"`` (failed poses give NaN rows; the result's ``ok`` mask
and ``errors`` messages say which and why).

``Arm`` and every result pickle (an ``Arm`` as its description's TOML text) and deep-copy, so
they can be sent to ``multiprocessing``, ``concurrent.futures`` or Dask; ``softarm.sweep`` maps
an evaluation over many designs or pose chunks, serially or on a Dask cluster.
"""

from ._softarm import (
    Arm,
    BoundedResult,
    EnergyResult,
    ForwardResult,
    IdentifyResult,
    InverseResult,
    JacobianResult,
    WorkspaceResult,
    __version__,
    builtin_names,
)
from ._sweep import sweep

__all__ = [
    "Arm",
    "BoundedResult",
    "EnergyResult",
    "ForwardResult",
    "IdentifyResult",
    "InverseResult",
    "JacobianResult",
    "WorkspaceResult",
    "__version__",
    "builtin_names",
    "sweep",
]
