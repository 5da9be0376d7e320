"""Deep covering options (Jinnai, Park, Machado & Konidaris, ICLR 2020).

Options for exploration built from a learned Laplacian eigenfunction. Importing the package
registers its Gymnasium environments under the `covering/` namespace.

For your own environment: `covering.discover(env, n_options)` (`covering.gym_discovery.discover`)
gives options, `covering.OptionsWrapper(env, options)` (`covering.wrappers.OptionsWrapper`)
lets any agent choose them, and `covering.load_options(DIR, env=env)`
(`covering.saved_options.load_options`) reads back what `covering discover` saved.
"""

__version__ = "0.1.0"

from covering.blas import pin_blas_kernels  # noqa: E402

pin_blas_kernels()   # before numpy loads: the same BLAS kernels on every x86-64 CPU

from covering import envs as _envs  # noqa: E402,F401  (registers environments)


def __getattr__(name: str):
    """`OptionsWrapper`, `discover` and `load_options` on first use: `import covering` stays
    light (no torch, no learners)."""
    if name == "OptionsWrapper":
        from covering.wrappers import OptionsWrapper

        return OptionsWrapper
    if name == "discover":
        from covering.gym_discovery import discover

        return discover
    if name == "load_options":
        from covering.saved_options import load_options

        return load_options
    raise AttributeError(f"module 'covering' has no attribute {name!r}")
