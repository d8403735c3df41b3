"""Source FMUs built into binaries with fmpy's CMake build, and the cache they are kept in: what the plant
FMUs (hil.plant.build) and the flight computer's FMU (hil.flight.fmu) share, with the C sources of the
one FMI 3.0 glue (hil/fmi: fmi3.c around a model's fmu_model.h, and lifecycle.c, the call sequence's
states and the live-instance table every glue keeps)."""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Iterable
from pathlib import Path

from hil.errors import BenchError

GLUE_DIR = Path(__file__).with_name("fmi")  # the FMI 3.0 glue every FMU here shares, and the call sequence's states
GLUE_SOURCES = tuple(sorted(GLUE_DIR.glob("*.[ch]")))
CMAKE_OPTIONS = {
    # fmpy's CMake project does not link libm; a non-Python host would then fail with `undefined symbol: sin`
    "CMAKE_SHARED_LINKER_FLAGS:STRING": "-Wl,--no-as-needed -lm",
    # warnings are errors; only the FMI functions (FMI2_Export, FMI3_Export) leave the library
    "CMAKE_C_FLAGS:STRING": "-Wall -Wextra -Werror -fvisibility=hidden",
}


class FmuBuildError(BenchError):
    """CMake or the C compiler failed; the message carries their output."""


@contextlib.contextmanager
def _output_to(log: Path):
    """Send this process's stdout and stderr (and so CMake's) to `log` while building."""
    sys.stdout.flush()
    sys.stderr.flush()
    with open(log, "wb") as sink:
        saved = [os.dup(1), os.dup(2)]
        try:
            for fd in (1, 2):
                os.dup2(sink.fileno(), fd)
            yield
        finally:
            for fd, copy in zip((1, 2), saved):
                os.dup2(copy, fd)
                os.close(copy)


@contextlib.contextmanager
def _cmake_on_path():
    """fmpy runs `cmake` from PATH; where the machine has none, the `cmake` package this one depends on
    does (its bin directory is on PATH only in an activated environment)."""
    if shutil.which("cmake"):
        yield
        return
    import cmake

    saved = os.environ.get("PATH", "")
    os.environ["PATH"] = os.pathsep.join([cmake.CMAKE_BIN_DIR, saved])
    try:
        yield
    finally:
        os.environ["PATH"] = saved


def build_description(identifier: str, sources: Iterable[str]) -> str:
    """sources/buildDescription.xml of an FMI 3.0 source FMU: its model identifier and C files."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    files = ET.SubElement(ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": identifier}),
                          "SourceFileSet", {"language": "C11"})
    for name in sources:
        ET.SubElement(files, "SourceFile", {"name": name})
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def compile_and_pack(unzipdir: Path, work: Path, target: Path, name: str, c_flags: str = "") -> None:
    """The binary built into `unzipdir` (its sources and descriptions in place) and the whole packed into
    `target`, which appears whole or not at all (`work` is on the target's file system); `c_flags` beside the
    warnings-are-errors ones."""
    from fmpy.build import build_platform_binary

    build_dir = work / "cmake"
    build_dir.mkdir()
    log = work / "build.log"
    options = dict(CMAKE_OPTIONS)
    options["CMAKE_C_FLAGS:STRING"] += f" {c_flags}" if c_flags else ""
    try:
        with _output_to(log), _cmake_on_path():
            build_platform_binary(unzipdir, build_dir=build_dir, cmake_options=options)
    except (subprocess.CalledProcessError, OSError) as error:
        raise FmuBuildError(f"building {name} failed ({error}):\n{log.read_text()}") from error
    partial = work / name  # this build's own: another process building the same FMU packs beside it
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
        for path in sorted(unzipdir.rglob("*")):
            if path.is_file():
                archive.write(path, path.relative_to(unzipdir).as_posix())
    partial.replace(target)
