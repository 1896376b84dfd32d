"""Point the ROS wheels' exported CMake targets at this machine's include directories.

The PyPI ROS 2 wheels are built in a manylinux image whose Python lives in
/opt/python/cp3X-cp3X. Their exported targets (``*Export*.cmake``) keep that interpreter's
include directory and its numpy include directory in INTERFACE_INCLUDE_DIRECTORIES; CMake's
generate step then fails with "includes non-existent path". This rewrites both to the
directories of the venv's own interpreter and numpy. Idempotent.

Usage: python tools/fix_cmake_exports.py VENV
"""

import pathlib
import re
import sys
import sysconfig

import numpy


def main(venv: str) -> int:
    share = pathlib.Path(venv) / 'share'
    python_include = sysconfig.get_paths()['include']
    numpy_include = numpy.get_include()
    numpy_pattern = re.compile(
        r'/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/_?core/include')
    python_pattern = re.compile(r'/opt/python/cp3\d+-cp3\d+/include/python3\.\d+')
    changed = 0
    for path in share.rglob('*.cmake'):
        text = path.read_text()
        if '/opt/python/' not in text:
            continue
        new = numpy_pattern.sub(numpy_include, text)
        new = python_pattern.sub(python_include, new)
        if new != text:
            path.write_text(new)
            changed += 1
    left = [p for p in share.rglob('*.cmake') if '/opt/python/' in p.read_text()]
    print(f'fix_cmake_exports: rewrote {changed} files; python include {python_include}, '
          f'numpy include {numpy_include}')
    if left:
        print('fix_cmake_exports: still naming /opt/python/: ' + ', '.join(map(str, left)))
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1]))
