"""One BLAS kernel on every x86-64 machine, so that one seed gives the same numbers on another
CPU, not only on the same one.

numpy's and scipy's OpenBLAS choose their matrix kernels by the CPU they find: AVX-512 kernels
on a CPU that has it, AVX2 ones on one that does not. The two sum in different orders, so a
product's last bit can differ, and a learning run that feeds such a product back (f evaluated
in numpy decides a termination set, which decides the data) then drifts: the same code and
seed gave Pinball online runs of 478,412 and 480,219 steps on two machines, and 478,412 again
on the second once the Haswell kernels were forced (docs/results/online.md, "Regenerated on a
new machine"). Importing `covering` therefore sets `OPENBLAS_CORETYPE=Haswell` (AVX2 and FMA, on
every x86-64 CPU since 2013) before numpy loads, unless the user has set it. On other CPUs
(ARM, or an x86 CPU without AVX2) nothing is set. torch's own kernels are not touched.

It only takes effect in a process where numpy is not yet loaded: the `covering` command, and
the sweep's workers, which inherit it (Ray's through their runtime environment). Where numpy
(or torch, which loads it) came first, nothing is set: this process already runs the native
kernels, and workers it starts must run the same ones, or a local sweep would not give a
serial one's numbers. Such a script can set the variable itself, before its imports.
"""

from __future__ import annotations

import os
import platform
import sys
from pathlib import Path

VARIABLE = "OPENBLAS_CORETYPE"
PINNED_CORE = "Haswell"
NEEDED_FLAGS = frozenset({"avx2", "fma"})   # what the Haswell kernels execute


def core_for(machine: str, cpu_flags: set[str] | frozenset[str]) -> str | None:
    """The OpenBLAS core type to pin on a CPU of this architecture and these flags, or None
    where the pinned kernels cannot run (not x86-64, or no AVX2 and FMA)."""
    if machine.lower() not in {"x86_64", "amd64"}:
        return None
    return PINNED_CORE if NEEDED_FLAGS <= set(cpu_flags) else None


def _cpuinfo_field(name: str, cpuinfo: str | Path) -> str | None:
    """The value of the first CPU's `name` line in /proc/cpuinfo (None where there is none)."""
    try:
        text = Path(cpuinfo).read_text()
    except OSError:
        return None
    for line in text.splitlines():
        if line.startswith(name):
            return line.partition(":")[2].strip()
    return None


def cpu_flags(cpuinfo: str | Path = "/proc/cpuinfo") -> frozenset[str]:
    """The instruction-set flags of the first CPU in /proc/cpuinfo (empty where there is none,
    as on macOS and Windows: nothing is pinned there)."""
    return frozenset((_cpuinfo_field("flags", cpuinfo) or "").split())


def cpu_model(cpuinfo: str | Path = "/proc/cpuinfo") -> str:
    """The CPU's model name (the architecture where /proc/cpuinfo has none), for the records
    of where a run ran."""
    return _cpuinfo_field("model name", cpuinfo) or platform.machine()


def pin_blas_kernels() -> str | None:
    """Set OPENBLAS_CORETYPE for this process and the ones it starts, unless it is set already
    or numpy is loaded (too late for this process); return the core type in force (None:
    OpenBLAS chooses)."""
    if VARIABLE not in os.environ and "numpy" not in sys.modules:
        core = core_for(platform.machine(), cpu_flags())
        if core is not None:
            os.environ[VARIABLE] = core
    return os.environ.get(VARIABLE)


def blas_env() -> dict[str, str]:
    """The variable as this process has it, for workers started elsewhere (Ray)."""
    return {VARIABLE: os.environ[VARIABLE]} if VARIABLE in os.environ else {}
