"""``hbm-core build-fmu``: build and validate the FMU (also in the background, for ``run``)."""

from __future__ import annotations

import os
import sys

from ..common.errors import ParameterError
from .console import UserError
from .signals import _raise_if_signalled


def _fmu_build():
    try:
        from fmu_src.build import BuildError, build
    except ImportError as exc:
        raise ParameterError("build-fmu", str(exc), "needs the FMU extra: pip install 'hbm-core[fmu]'") from None

    def build_here(*a, **kw):
        try:
            return build(*a, **kw)
        except BuildError as exc:  # no C compiler, no shared libpython, not Linux: one line, exit 2
            raise UserError(f"hbm-core: error: the FMU cannot be built here: {str(exc).splitlines()[0]}") from None
    return build_here


class _BackgroundBuild:
    """`build_fmu.py --out DIR` in a second process: the build (1.4 s: pythonfmu, the C compiler, zip,
    fmpy's validation) overlaps the frequency response on a second core. ``result()`` is (path, problems)
    as fmu_src.build.build returns them, or the build's one-line error (exit 2)."""

    def __init__(self, out):
        import subprocess
        import hbm_core
        here = os.path.dirname(os.path.dirname(os.path.abspath(hbm_core.__file__)))  # this hbm_core and fmu_src
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (here, os.environ.get("PYTHONPATH")) if p))
        code = "import sys; from fmu_src.build import main; sys.exit(main(sys.argv[1:]))"
        self.out = out
        self.proc = subprocess.Popen([sys.executable, "-c", code, "--out", out], env=env, stdin=subprocess.DEVNULL,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def result(self):
        stdout, stderr = self.proc.communicate()
        _raise_if_signalled()
        problems = [l.strip() for l in stdout.splitlines() if l.startswith("  ")]
        if self.proc.returncode not in (0, 1) or "fmpy validate:" not in stdout:
            lines = [l for l in stderr.strip().splitlines() if l.strip()]
            why = lines[-1] if lines else f"exit code {self.proc.returncode}"
            raise UserError(f"hbm-core: error: building the FMU failed: {why.removeprefix('build_fmu.py: error: ')}")
        return os.path.join(self.out, "HypoidGearPair.fmu"), problems

    def stop(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def cmd_build_fmu(args):
    from .outdir import _prepare_out
    _prepare_out(args.out)   # the folder's lock: a second build-fmu into it is refused, naming the first
    path, problems = _fmu_build()(args.out, validate=True, quiet=args.quiet, ssp=args.ssp, pythons=args.python,
                                  discover=not args.no_discover, starts=args.start)
    return 1 if problems else 0
