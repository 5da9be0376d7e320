"""The BLAS kernel pin (covering.blas): which CPUs get it, and that importing covering applies
it to numpy in a fresh process."""

import os
import platform
import subprocess
import sys

import pytest

from covering.blas import PINNED_CORE, blas_env, core_for, cpu_flags, cpu_model

MATMUL = ("import hashlib, numpy as np; r = np.random.default_rng(0); "
          "a = r.standard_normal((64, 300)).astype(np.float32); "
          "b = r.standard_normal((300, 300)).astype(np.float32); "
          "print(hashlib.sha256((a @ b).tobytes()).hexdigest())")


def _python(code: str, **env: str) -> str:
    clean = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    done = subprocess.run([sys.executable, "-c", code], env={**clean, **env},
                          capture_output=True, text=True, check=True)
    return done.stdout.strip()


def test_core_for_pins_haswell_only_on_x86_64_with_avx2_and_fma():
    assert core_for("x86_64", {"sse2", "avx2", "fma", "avx512f"}) == "Haswell"
    assert core_for("AMD64", {"avx2", "fma"}) == "Haswell"
    assert core_for("x86_64", {"sse2", "avx"}) is None        # pre-2013: the kernels would fault
    assert core_for("x86_64", {"avx2"}) is None
    assert core_for("aarch64", {"avx2", "fma"}) is None       # another architecture


def test_cpu_flags_and_model_read_the_first_cpu(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nmodel name\t: Test CPU 9000\nflags\t\t: fpu avx2 fma\n\n"
                    "processor\t: 1\nflags\t\t: fpu\n")
    assert cpu_flags(info) == {"fpu", "avx2", "fma"}
    assert cpu_model(info) == "Test CPU 9000"
    assert cpu_flags(tmp_path / "missing") == frozenset()
    assert cpu_model(tmp_path / "missing") == platform.machine()


def test_importing_covering_sets_the_core_unless_the_user_did():
    expected = core_for(platform.machine(), cpu_flags()) or ""
    show = "import os, covering; print(os.environ.get('OPENBLAS_CORETYPE', ''))"
    assert _python(show) == expected
    assert _python(show, OPENBLAS_CORETYPE="Zen") == "Zen"
    # numpy first: too late for this process, so its workers are left as it is
    late = "import numpy, os, covering; print(os.environ.get('OPENBLAS_CORETYPE', ''))"
    assert _python(late) == ""


def test_the_suite_runs_with_the_pin_its_workers_inherit():
    from covering.blas import pin_blas_kernels

    assert pin_blas_kernels() == (core_for(platform.machine(), cpu_flags()) or None)


def test_blas_env_passes_the_variable_on(monkeypatch):
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Haswell")
    assert blas_env() == {"OPENBLAS_CORETYPE": "Haswell"}
    monkeypatch.delenv("OPENBLAS_CORETYPE")
    assert blas_env() == {}


@pytest.mark.skipif(core_for(platform.machine(), cpu_flags()) is None,
                    reason="the pin applies to x86-64 CPUs with AVX2 and FMA only")
def test_numpy_after_covering_computes_with_the_pinned_kernels():
    # the same bits as a process told to use them itself; on an AVX-512 CPU the native
    # kernels give other bits for this product, so an import that came too late would show
    assert _python("import covering; " + MATMUL) == _python(MATMUL, OPENBLAS_CORETYPE=PINNED_CORE)
