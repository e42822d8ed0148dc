"""Repair the CMake exports of the ROS 2 Jazzy PyPI wheels.

The wheels' exported targets name include directories of the machine they were
built on (/opt/python/cpXY-cpXY/...), so CMake refuses any package that links
them ("includes non-existent path"). This rewrites those paths to this
interpreter's include directory and numpy's, in place. Running it again finds
nothing left to rewrite, so it is idempotent.
"""

import re
import sys
import sysconfig
from pathlib import Path

import numpy

NUMPY_PATH = re.compile(
    r"/opt/python/cp\d+-cp\d+t?/lib/python\d+\.\d+t?/site-packages/numpy/(?:_core|core)/include"
)
PYTHON_PATH = re.compile(r"/opt/python/cp\d+-cp\d+t?/include/python\d+\.\d+t?")


def repair(prefix: Path) -> int:
    python_include = sysconfig.get_paths()["include"]
    numpy_include = numpy.get_include()
    changed = 0
    for cmake_file in prefix.glob("share/*/cmake/*.cmake"):
        text = cmake_file.read_text()
        fixed = NUMPY_PATH.sub(numpy_include, text)
        fixed = PYTHON_PATH.sub(python_include, fixed)
        if fixed != text:
            cmake_file.write_text(fixed)
            changed += 1
    return changed


if __name__ == "__main__":
    prefix = Path(sys.argv[1] if len(sys.argv) > 1 else sys.prefix)
    print(f"fix_wheel_cmake: rewrote {repair(prefix)} CMake file(s) under {prefix}")
