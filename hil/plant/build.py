"""Build `Spacecraft.fmu` (FMI 2.0 or 3.0) or `SpacecraftCAN.fmu` (FMI 3.0 with an FMI-LS-BUS CAN terminal)
from their sources (package data `hil.plant.fmu`, the checkout's fmu/, and the ICD's DBC) with fmpy's
source-FMU build, cached by a hash of the sources in the user cache directory; and unpack an FMU once
per content into the same cache, where every plant instance loads it from."""

from __future__ import annotations

import hashlib
import io
import shutil
import tempfile
import uuid
import zipfile
from collections.abc import Callable
from datetime import UTC, datetime
from importlib.metadata import version
from importlib.resources import files
from pathlib import Path

from hil.cache import cache_dir
from hil.source_fmu import GLUE_SOURCES, compile_and_pack

FMU_SOURCE_DIR = Path(str(files("hil.plant.fmu")))
MODEL_IDENTIFIER = "Spacecraft"
FMI_VERSIONS = {2: "fmi2", 3: "fmi3"}  # an FMI version's folder in the cache


def source_files() -> list[Path]:
    return [FMU_SOURCE_DIR / "modelDescription.xml", *sorted((FMU_SOURCE_DIR / "sources").glob("*.[ch]")),
            *GLUE_SOURCES]


def source_hash() -> str:
    from hil.icd import lsbus
    from hil.icd.database import DBC_PATH  # the network FMU's frames are compiled from it

    writers = [*(Path(__file__).with_name(name) for name in ("fmi3.py", "network_fmu.py")),
               Path(lsbus.__file__)]  # they write what ships
    digest = hashlib.sha256()
    for path in [*source_files(), DBC_PATH, *writers]:
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def build_fmu(force: bool = False, fmi: int = 2, network: bool = False,
              announce: Callable[[], None] | None = None) -> Path:
    """Return the path of an FMU built from the current sources, building it only if the sources changed:
    FMI 2.0 co-simulation (`fmi` 2, fmi2.c) or FMI 3.0 (`fmi` 3, fmi3.c), the one model either way; with
    `network`, SpacecraftCAN.fmu, the FMI 3.0 network FMU (hil.plant.network_fmu). `announce()` is called
    when it builds (not when the cache has the FMU)."""
    if fmi not in FMI_VERSIONS:
        raise ValueError(f"fmi must be one of {sorted(FMI_VERSIONS)}, not {fmi!r}")
    if network and fmi != 3:
        raise ValueError("the network FMU is an FMI 3.0 FMU (FMI-LS-BUS needs clocks)")
    from hil.plant.network_fmu import MODEL_IDENTIFIER as NETWORK_IDENTIFIER

    folder, identifier = ("lsbus", NETWORK_IDENTIFIER) if network else (FMI_VERSIONS[fmi], MODEL_IDENTIFIER)
    target = cache_dir() / f"fmu-{source_hash()}" / folder / f"{identifier}.fmu"
    if target.exists() and not force:
        return target
    if announce:
        announce()
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as work:
        unzipdir = Path(work).resolve() / "unzipped"
        (unzipdir / "sources").mkdir(parents=True)
        _stamped_sources(unzipdir, fmi, network)
        compile_and_pack(unzipdir, Path(work), target, f"{identifier}.fmu")
    return target


def guid(network: bool = False) -> str:
    """The FMU's GUID, derived from its sources: a rebuild of the same sources is the same FMU (the network
    FMU, another model, has its own)."""
    kind = "fmu-lsbus" if network else "fmu"
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"spacecraft-hil/{kind}/{source_hash()}")) + "}"


def _stamped_sources(unzipdir: Path, fmi: int, network: bool = False) -> None:
    """The sources as the FMU ships them: modelDescription.xml with its GUID, tool and date filled in (for
    FMI 3.0 written from it, with sources/buildDescription.xml and the ICD's frame table in C; for the
    network FMU also its terminal and manifest), and guid.h, which gives the glue the same GUID (any
    importer rebuilding from these sources gets it too)."""
    token = guid(network)
    stamp = {"@GUID@": guid(), "@VERSION@": version("spacecraft-hil"),
             "@DATE@": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")}
    text = (FMU_SOURCE_DIR / "modelDescription.xml").read_text()
    for key, value in stamp.items():
        text = text.replace(key, value)
    if fmi == 3:
        from hil.icd import lsbus
        from hil.plant import network_fmu
        from hil.plant.fmi3 import build_description, model_description

        identifier = network_fmu.MODEL_IDENTIFIER if network else None
        (unzipdir / "sources" / "buildDescription.xml").write_text(build_description(text, identifier))
        text = model_description(text)
        for name, content in zip(("icd.h", "icd.c"), network_fmu.icd_sources()):
            (unzipdir / "sources" / name).write_text(content)
        if network:
            text = network_fmu.model_description(text, token)
            lsbus.write_terminal(unzipdir)
    (unzipdir / "modelDescription.xml").write_text(text)
    for path in source_files()[1:]:
        shutil.copy(path, unzipdir / "sources")
    (unzipdir / "sources" / "guid.h").write_text("/* Written by the build from a hash of the sources. */\n"
                                                 f'#define MODEL_GUID "{token}"\n')


def unpacked(fmu: Path | bytes) -> Path:
    """The FMU (a file, or its bytes as shipped to a campaign worker) unpacked into the cache, once per
    content: plant instances load its binary from there, and nothing is left in the temp directory,
    however the process ends."""
    data = fmu if isinstance(fmu, bytes) else Path(fmu).read_bytes()
    target = cache_dir() / "unpacked" / hashlib.sha256(data).hexdigest()[:16]
    if not target.is_dir():
        target.parent.mkdir(parents=True, exist_ok=True)
        partial = Path(tempfile.mkdtemp(dir=target.parent, prefix=".partial-"))
        try:
            with zipfile.ZipFile(io.BytesIO(data)) as archive:
                archive.extractall(partial)
            partial.rename(target)  # atomic: another process unpacking the same FMU finds it whole or not at all
        except OSError:
            if not target.is_dir():
                raise
        finally:
            shutil.rmtree(partial, ignore_errors=True)
    return target
