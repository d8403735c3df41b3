"""Build `Spacecraft.fmu` from `fmu/` with fmpy's source-FMU build, cached by a hash of the sources."""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

FMU_SOURCE_DIR = Path(__file__).resolve().parents[2] / "fmu"
MODEL_IDENTIFIER = "Spacecraft"
# fmpy's CMake project does not link libm; a non-Python host would then fail with `undefined symbol: sin`.
CMAKE_OPTIONS = {"CMAKE_SHARED_LINKER_FLAGS:STRING": "-Wl,--no-as-needed -lm"}


class FmuBuildError(RuntimeError):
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


def cache_dir() -> Path:
    return Path(os.environ.get("HIL_CACHE_DIR", FMU_SOURCE_DIR.parent / "build"))


def source_files() -> list[Path]:
    return [FMU_SOURCE_DIR / "modelDescription.xml", *sorted((FMU_SOURCE_DIR / "sources").glob("*.[ch]"))]


def source_hash() -> str:
    digest = hashlib.sha256()
    for path in source_files():
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def build_fmu(force: bool = False) -> Path:
    """Return the path of an FMU built from the current sources, building it only if the sources changed."""
    target = cache_dir() / f"fmu-{source_hash()}" / f"{MODEL_IDENTIFIER}.fmu"
    if target.exists() and not force:
        return target
    from fmpy.build import build_platform_binary

    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as work:
        unzipdir = Path(work).resolve() / "unzipped"
        (unzipdir / "sources").mkdir(parents=True)
        shutil.copy(FMU_SOURCE_DIR / "modelDescription.xml", unzipdir)
        for path in source_files()[1:]:
            shutil.copy(path, unzipdir / "sources")
        build_dir = Path(work) / "cmake"
        build_dir.mkdir()
        log = Path(work) / "build.log"
        try:
            with _output_to(log):
                build_platform_binary(unzipdir, build_dir=build_dir, cmake_options=dict(CMAKE_OPTIONS))
        except (subprocess.CalledProcessError, OSError) as error:
            raise FmuBuildError(f"building {MODEL_IDENTIFIER}.fmu failed ({error}):\n{log.read_text()}") from error
        partial = target.with_suffix(".partial")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
            for path in sorted(unzipdir.rglob("*")):
                if path.is_file():
                    archive.write(path, path.relative_to(unzipdir).as_posix())
        partial.replace(target)
    return target
