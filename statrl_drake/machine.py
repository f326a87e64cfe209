"""The facts about the machine that decide whether a run's numbers repeat bit for bit.

The same seed gives the same trial on one machine, on every backend. On another machine the
numbers that pass through BLAS (the matrix products and solves of LSCDE, the GP, LSPI,
M-PGPE's model draws) can differ in their last bits: OpenBLAS picks its kernels by CPU (the
``architecture`` below, which the ``OPENBLAS_CORETYPE`` environment variable overrides), and
another numpy or scipy ships another OpenBLAS. A learning run amplifies those last bits
into other trajectories, so its numbers are then reproducible in distribution (the same
claims, means within their standard errors), not digit for digit. Measured on the README's
main job (one fig10_9 run of M-PGPE with LSCDE, seed 0): with OpenBLAS's Haswell kernels
the real return goes from -0.96 to +0.75; with ``OPENBLAS_CORETYPE=Sandybridge`` (no
AVX2) the fitted LSCDE picks the same sigma and lambda, the first test return agrees to 14
digits, and the run ends at -0.10 (``Prescott``, SSE3 only: +0.35). :func:`machine_info` is
written into every run's ``summary.json`` (``meta.machine``), so that two runs that differ
can be told apart by it. The BLAS thread count it records is the writing process's; trials
run with one BLAS thread (the runner limits it).
"""

from __future__ import annotations

import platform

__all__ = ["machine_info"]


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as lines:
            for line in lines:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_info() -> dict:
    """The CPU, the BLAS libraries in use (with the kernel set each picked) and the versions
    of Python, numpy, scipy and Drake, as a JSON-ready dict.

    Examples
    --------
    >>> info = machine_info()
    >>> sorted(info)
    ['blas', 'cpu', 'drake', 'numpy', 'os', 'python', 'scipy']
    """
    import numpy
    import scipy
    import scipy.linalg  # noqa: F401 - loads scipy's own BLAS, so it is listed
    from threadpoolctl import threadpool_info

    blas = [
        {
            "library": f"{d.get('internal_api', '?')} {d.get('version') or '?'}",
            "architecture": d.get("architecture"),
            "threads": d.get("num_threads"),
            "prefix": d.get("prefix"),
        }
        for d in threadpool_info()
        if d.get("user_api") == "blas"
    ]
    return {
        "cpu": _cpu_model(),
        "blas": blas,
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "drake": _version("drake"),
        "os": platform.platform(),
    }


def _version(distribution: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return None
