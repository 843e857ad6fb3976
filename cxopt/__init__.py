"""cxopt: grasp synthesis for multi-fingered hands by nonlinear optimisation in the CX-space.

    import cxopt
    grasps = cxopt.solve("paper_utah_mit_sphere", "optimal", starts=8)   # verified grasps, best first
"""

import os
from importlib.metadata import PackageNotFoundError, version

from .errors import CxoptError

# One thread per process for the linear algebra under Ipopt (MUMPS' OpenMP, OpenBLAS): the KKT
# systems are small, extra threads only spin, and parallelism comes from solving starts in
# separate workers (cxopt batch). Set these variables before importing cxopt to override.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

try:
    __version__ = version("cxopt")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0.0.0"

__all__ = ["CxoptError", "__version__", "load_instance", "solve"]


def __getattr__(name):  # lazy: the CLI's --version should not import CasADi and Pinocchio
    if name == "solve":
        from .pipeline import solve
        return solve
    if name == "load_instance":
        from .instance import load_instance
        return load_instance
    raise AttributeError(name)
