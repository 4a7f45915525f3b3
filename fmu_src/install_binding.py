"""The FMU's binaries (fmu_src/binding.c: linux64, and win64 with mingw-w64 if installed) are compiled once when the project is installed (pyproject.toml's [tool.setuptools] ext-modules and cmdclass name this command), so that
`hbm-core build-fmu` needs no C compiler. It is not a Python extension module: it embeds
whichever CPython >= 3.10 it finds at run time (fmu_src/pyapi.h), so it is built without Python.h and
without libpython. Where it cannot be built (no compiler, not linux x86_64) the install still succeeds
and build-fmu compiles it itself, or says why it cannot."""

import os
import sys

from setuptools.command.build_ext import build_ext

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))   # the project root


class BuildBinding(build_ext):
    def build_extension(self, ext):
        out = self.get_ext_fullpath(ext.name)
        os.makedirs(os.path.dirname(out), exist_ok=True)
        sys.path.insert(0, HERE)
        try:
            from fmu_src.build import MINGW, BuildError, compile_binary, compile_win64
            if ext.name.endswith("_win64"):  # binaries/win64 (a PE DLL under the extension's file name)
                import shutil
                if shutil.which(MINGW):
                    compile_win64(out)
                else:
                    print(f"hbm-core: no {MINGW}: FMUs are built without binaries/win64", file=sys.stderr)
            else:
                compile_binary(out)
        except (BuildError, OSError) as exc:
            print(f"hbm-core: the FMU's binary {ext.name} was not built at install ({exc}); build-fmu will "
                  f"compile it if it can", file=sys.stderr)
        finally:
            sys.path.remove(HERE)
