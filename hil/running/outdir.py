"""A command's output directory: one command at a time (a lock on the directory itself: no lock file to
outlive it), and an earlier result kept until this one replaces it. A run writes beside the earlier
run: its log streams to `run.partial.mcap`, its summary and plots go to a hidden staging directory, and
only when it has its verdict are they swapped in, file by file, each by a rename. A run refused,
crashed, interrupted or killed before then leaves the earlier result as it was (its own log, as far as
it was recorded, stays as `run.partial.mcap`) and removes the directories it made."""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from hil.errors import BadInputError
from hil.reporting.files import (
    ESTIMATION_PLOT,
    PLOTS,
    REPORT_PAGE,
    REQUIREMENTS_PLOT,
    SUMMARY_JSON,
    TIMING_PLOT,
)

RUN_LOG = "run.mcap"
PARTIAL_LOG = "run.partial.mcap"  # the log as it streams, and what an unfinished run leaves
STAGING = ".hil-staging"
# report.html among them: an earlier run's page goes with its results, and the new one is written from the new
ARTEFACTS = (RUN_LOG, PARTIAL_LOG, SUMMARY_JSON, *PLOTS, TIMING_PLOT, ESTIMATION_PLOT, REQUIREMENTS_PLOT,
             REPORT_PAGE)
CAMPAIGN_MARKS = ("spec.json", "cases.jsonl")  # a directory holding these is a campaign's
RUN_MARKS = (RUN_LOG, SUMMARY_JSON)


class OutputError(BadInputError):
    """The output directory cannot take this command's results."""


@dataclass(frozen=True)
class RunDirectory:
    """Where a run writes while it flies (`staging`, `partial_log`), and where its results land."""

    path: Path
    staging: Path
    partial_log: Path
    artefacts: tuple[str, ...]
    earlier: tuple[str, ...] = ()  # the results of an earlier run it held when claimed

    def commit(self) -> None:
        """Swap this run's results in: each artefact it made replaces the earlier one (a rename: a reader
        sees the old file or the new, and a symbolic link is replaced, never followed); an earlier run's
        artefact this run did not make is removed, so two runs never mix."""
        for name in self.artefacts:
            staged, final = self.staging / name, self.path / name
            if name == RUN_LOG and not staged.exists() and self.partial_log.exists():
                staged = self.partial_log
            if staged.exists():
                os.replace(staged, final)
            else:
                final.unlink(missing_ok=True)


def _missing_parents(path: Path) -> list[Path]:
    """`path` and those of its ancestors that do not exist, innermost first."""
    missing = []
    while not path.exists() and not path.is_symlink() and path != path.parent:
        missing.append(path)
        path = path.parent
    return missing


def _takes_files(folder: Path) -> str | None:
    """Why `folder` cannot take a new file (a file made there and removed again), or None when it can."""
    try:
        handle, probe = tempfile.mkstemp(dir=folder, prefix=".hil-probe-")
    except OSError as error:
        return error.strerror or str(error)
    os.close(handle)
    os.unlink(probe)
    return None


def check_output_dir(path: Path, what: str) -> None:
    """Refuse, before any work, a directory a command will write into (made if need be) that cannot be
    had: a file is in the way, or the folder it would be made in takes no files. Names the path given."""
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise OutputError(f"cannot write {what} to {path}: {existing} is not a directory")
    problem = _takes_files(existing)
    if problem:
        raise OutputError(f"cannot write {what} to {path}: {problem}")


def check_output_file(path: Path, what: str) -> None:
    """Refuse, before any work, a file a command will write that cannot be: its folder missing, not a
    folder or taking no files, or a directory at the path itself. Names the path given."""
    if path.is_dir():
        raise OutputError(f"cannot write {what} to {path}: it is a directory")
    folder = path.parent
    if not folder.is_dir():
        reason = "is not a directory" if folder.exists() else "does not exist"
        raise OutputError(f"cannot write {what} to {path}: the folder {folder} {reason}")
    problem = _takes_files(folder)
    if problem:
        raise OutputError(f"cannot write {what} to {path}: {problem}")


def holds_run(path: Path) -> list[str]:
    """The run artefacts a directory holds (none for a directory that is not there)."""
    return [name for name in ARTEFACTS if (path / name).exists()]


def refuse_another_run(path: Path, what: str, own: str | None = None) -> None:
    """Refuse, before any work, a directory holding another run's results: any run's, or, with `own`, any
    but an earlier run of the scenario named so (which a new one of the same replaces)."""
    held = holds_run(path)
    if not held or (own is not None and _scenario_of(path) == own):
        return
    raise OutputError(f"{path} holds the results of another run ({', '.join(held)}): {what} goes to a fresh "
                      "directory" + (" or its own earlier one" if own else "") + "; choose another --out")


def _scenario_of(path: Path) -> str | None:
    try:
        return json.loads((path / SUMMARY_JSON).read_text()).get("scenario")
    except (OSError, ValueError, AttributeError):
        return None


@contextlib.contextmanager
def locked(out_dir: Path, marks: tuple[str, ...] = CAMPAIGN_MARKS, what: str = "a run") -> Iterator[Path]:
    """`out_dir`, created if need be and locked for this command; refused if it is busy, not a directory,
    or holds `marks` (another kind of result). The directories made for it are removed again if the
    command leaves nothing in them."""
    made = _missing_parents(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(f"cannot write {what} to {out_dir}: it is not a directory") from None
    except OSError as error:
        raise OutputError(f"cannot write {what} to {out_dir}: {error.strerror}") from None
    try:
        problem = _takes_files(out_dir)
        if problem:
            raise OutputError(f"cannot write {what} to {out_dir}: {problem}")
        handle = os.open(out_dir, os.O_RDONLY | os.O_DIRECTORY)
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as error:
            os.close(handle)
            if error.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise OutputError(f"{out_dir}: another command is writing there now; choose another --out") from None
            raise
        try:
            held = [name for name in marks if (out_dir / name).exists()]
            if held:
                raise OutputError(f"{out_dir} holds another kind of result ({', '.join(held)}): choose another "
                                  "--out for " + what)
            yield out_dir
        finally:
            os.close(handle)
    finally:
        for folder in made:
            with contextlib.suppress(OSError):
                folder.rmdir()  # only if empty: the command made it and left nothing there


@contextlib.contextmanager
def claimed(out_dir: Path, artefacts: tuple[str, ...] = ARTEFACTS) -> Iterator[RunDirectory]:
    """A run's directory, locked, with a fresh staging directory; `commit()` swaps the run's results in.
    Without a commit, the directory holds what it held before, and the run's log as far as it got."""
    with locked(out_dir) as path:
        staging = path / STAGING
        shutil.rmtree(staging, ignore_errors=True)  # a killed run's, from before: it never had a verdict
        staging.mkdir()
        try:
            earlier = tuple(name for name in holds_run(path) if name != PARTIAL_LOG)
            yield RunDirectory(path, staging, path / PARTIAL_LOG, artefacts, earlier)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
