"""The project is described in pyproject.toml; this file only adds our FMU binary to built
packages: ``build_py`` compiles ``fmus/native`` for the building Python into
``fmus/native/prebuilt`` (``fmus.build.write_prebuilt``), and the wheel is then a platform
wheel (``cpXY-cpXY-linux_*``), so a user who installs it needs no C compiler. A source
install compiles it the same way; without a compiler there, the FMU build compiles it
later (``auvtrack build`` says so if it cannot)."""
import sys
from pathlib import Path

from setuptools import Distribution, setup
from setuptools.command.build_py import build_py


class BuildWithBinary(build_py):
    def run(self):
        super().run()
        if self.editable_mode:   # a checkout compiles at FMU build time
            return
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from fmus.build import FmuBuildError, write_prebuilt
        try:
            write_prebuilt(Path(self.build_lib) / "fmus" / "native" / "prebuilt")
        except FmuBuildError as e:
            self.warn(f"the FMU binary is not prebuilt ({e}); `auvtrack build` will compile it")


class BinaryDistribution(Distribution):
    def has_ext_modules(self):
        return True


setup(cmdclass={"build_py": BuildWithBinary}, distclass=BinaryDistribution)
