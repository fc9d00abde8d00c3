"""Taichi initialisation: one place that chooses the arch, float precision and threads."""

from __future__ import annotations

import warnings

ARCHES = ("cpu", "gpu", "cuda", "vulkan", "metal")
PRECISIONS = ("f32", "f64")
CPU_ARCHES = ("x64", "arm64")  # what Taichi reports for --arch cpu (Linux/Windows, Apple)

_current: dict | None = None


def init(arch: str = "cpu", precision: str = "f32", threads: int | None = None,
         debug: bool = False, quiet: bool = False) -> dict:
    """Initialise Taichi once per (arch, precision); a second call with the same choice is a
    no-op. ``quiet``: without Taichi's start-up line (``--quiet``), which otherwise goes to
    stderr so that stdout keeps the results.

    Re-initialising with another choice invalidates every field made before (Taichi's rule).
    """
    global _current
    from tisph.base.errors import UserError

    if arch not in ARCHES:
        raise UserError(f"unknown arch {arch!r}: choose one of {', '.join(ARCHES)}")
    if precision not in PRECISIONS:
        raise UserError(f"unknown precision {precision!r}: choose f32 or f64")
    if threads is not None and threads < 1:
        raise UserError(f"threads must be >= 1, got {threads}", param="threads")
    want = {"arch": arch, "precision": precision, "threads": threads, "debug": debug}
    if _current is not None and {k: _current[k] for k in want} == want:
        return _current
    warnings.filterwarnings("ignore", category=DeprecationWarning, module="taichi")
    import taichi as ti

    if _current is not None:
        ti.reset()
        _current = None  # until a start succeeds (a refused arch leaves nothing half-set)
    if arch in ("vulkan", "metal") and precision == "f64":
        raise UserError(f"precision f64 is not available on {arch}: use f32 or the cpu "
                        "or cuda arch", param="precision")
    if arch == "gpu":
        # Taichi's own ti.gpu also probes OpenGL, which crashed the process (SIGSEGV) on a
        # headless machine without CUDA (measured): try the GPU backends one by one instead
        tried = ("cuda",) if precision == "f64" else ("cuda", "vulkan", "metal")
        for cand in tried:
            actual = _start(ti, cand, precision, threads, debug, quiet)
            if actual == cand:
                break
        else:
            raise UserError(f"no GPU backend ({', '.join(tried)}) is available on this "
                            "machine; use --arch cpu")
    else:
        actual = _start(ti, arch, precision, threads, debug, quiet)
        if actual != arch and not (arch == "cpu" and actual in CPU_ARCHES):
            raise UserError(f"arch {arch!r} is not available on this machine (Taichi fell "
                            f"back to {actual}); use --arch cpu")
    _current = dict(want, actual=actual)
    return _current


def _start(ti, arch: str, precision: str, threads: int | None, debug: bool,
           quiet: bool = False) -> str:
    """ti.init on one arch; returns the arch Taichi actually started on (x64 or arm64 when
    it fell back to the CPU)."""
    import contextlib
    import sys

    from tisph.base.errors import UserError

    ti_arch = {"cpu": ti.cpu, "cuda": ti.cuda, "vulkan": ti.vulkan, "metal": ti.metal}[arch]
    kwargs = dict(arch=ti_arch, default_fp=ti.f32 if precision == "f32" else ti.f64,
                  default_ip=ti.i32, offline_cache=True, log_level=ti.WARN, debug=debug)
    if threads is not None and arch == "cpu":
        kwargs["cpu_max_num_threads"] = threads
    if arch != "cpu":
        # a missing driver is reported by our one-line error, not by Taichi's warnings
        kwargs["log_level"] = ti.ERROR
        ti.set_logging_level(ti.ERROR)
    try:
        import io

        banner = io.StringIO() if quiet else sys.stderr  # "[Taichi] Starting on arch=..."
        with contextlib.redirect_stdout(banner):
            ti.init(**kwargs)
    except Exception as exc:  # pragma: no cover - depends on the machine
        raise UserError(f"cannot start Taichi on arch {arch!r} ({exc}); try --arch cpu") from exc
    finally:
        ti.set_logging_level(ti.WARN)
    _plain_source_positions()
    return str(ti.lang.impl.current_cfg().arch).split(".")[-1]


def _plain_source_positions() -> None:
    """Taichi formats a source position (file, line, the line with a caret under the node)
    for every AST node of every kernel it compiles, and does so through ``TextWrapper`` even
    when the kernel then comes from the offline cache: 0.65 of the 4.3 s of a warm BFS
    start (``benchmarks/results/startup.md``). The same position without the wrapping: the
    file, the line, the source line and its caret, so compile errors still point at the
    code. Left alone when this Taichi has no such method."""
    try:
        from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext
    except ImportError:  # pragma: no cover - another Taichi layout
        return
    if not hasattr(ASTTransformerContext, "get_pos_info") or getattr(
            ASTTransformerContext.get_pos_info, "_tisph_plain", False):
        return

    def get_pos_info(self, node) -> str:
        line = node.lineno + self.lineno_offset
        msg = f'File "{self.file}", line {line}, in {self.func.func.__name__}:\n'
        src = self.src[node.lineno - 1]
        start = self.indent + node.col_offset
        end = (self.indent + node.end_col_offset if node.end_lineno == node.lineno
               else len(src.rstrip()))
        return msg + src + "\n" + " " * start + "^" * max(end - start, 1) + "\n"

    get_pos_info._tisph_plain = True
    ASTTransformerContext.get_pos_info = get_pos_info


def current() -> dict | None:
    return _current


def float_dtype():
    import taichi as ti

    if _current is None:
        raise RuntimeError("tisph.base.backend.init() must be called first")
    return ti.f32 if _current["precision"] == "f32" else ti.f64
