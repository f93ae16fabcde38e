"""Builds the `dcoupling` Python package through CMake (see pyproject.toml).

The version is CMakeLists.txt's project(VERSION), the one source. DCOUPLING_CMAKE_BUILD_DIR
reuses an already configured build tree (the test suite's) instead of configuring a new one.
"""
import os
import pathlib
import re
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = pathlib.Path(__file__).resolve().parent


def project_version():
    text = (ROOT / "CMakeLists.txt").read_text()
    match = re.search(r"project\(dcoupling VERSION ([0-9.]+)", text)
    if not match:
        raise RuntimeError("CMakeLists.txt: expected project(dcoupling VERSION x.y.z)")
    return match.group(1)


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build_dir = os.environ.get("DCOUPLING_CMAKE_BUILD_DIR")
        if build_dir:
            build_dir = pathlib.Path(build_dir)
        else:
            build_dir = pathlib.Path(self.build_temp).resolve() / "cmake"
            subprocess.check_call(["cmake", "-S", str(ROOT), "-B", str(build_dir), "-DCMAKE_BUILD_TYPE=Release",
                                   "-DDCOUPLING_UNITY_BUILD=ON", "-DDCOUPLING_BUILD_TESTS=OFF",
                                   "-DDCOUPLING_BUILD_APPS=OFF", "-DDCOUPLING_PYTHON=ON",
                                   f"-DPython3_EXECUTABLE={sys.executable}"])
        jobs = str(os.cpu_count() or 2)
        subprocess.check_call(["cmake", "--build", str(build_dir), "--target", "dcoupling_python", "-j", jobs])
        package = build_dir / "python" / "dcoupling"
        destination = pathlib.Path(self.get_ext_fullpath(ext.name)).parent
        destination.mkdir(parents=True, exist_ok=True)
        for item in package.iterdir():
            if item.is_file():
                shutil.copy2(item, destination / item.name)


setup(
    version=project_version(),
    packages=[],
    ext_modules=[Extension("dcoupling._core", sources=[])],
    cmdclass={"build_ext": CMakeBuild},
    zip_safe=False,
)
