"""Deep covering options (Jinnai, Park, Machado & Konidaris, ICLR 2020).

Options for exploration built from a learned Laplacian eigenfunction. Importing the package
registers its Gymnasium environments under the `covering/` namespace.
"""

__version__ = "0.1.0"

from covering.blas import pin_blas_kernels  # noqa: E402

pin_blas_kernels()   # before numpy loads: the same BLAS kernels on every x86-64 CPU

from covering import envs as _envs  # noqa: E402,F401  (registers environments)
from covering.wrappers import OptionsWrapper  # noqa: E402

__all__ = ["OptionsWrapper", "__version__"]
