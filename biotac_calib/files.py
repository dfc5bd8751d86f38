"""Atomic output: write beside the target under a temporary name, move into place on success.

``atomic_path`` does it for one file; ``StagedOutputs`` for every output of a command, so a
run that fails late (a plot, a lab export) leaves no new or changed file behind.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from types import TracebackType

from biotac_calib.errors import BiotacCalibError, UsageError, param


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path that replaces ``target`` only if the block succeeds.

    The temporary file lives in the target's folder so the final rename is atomic; on any
    exception it is removed, so no half-written output is ever left behind.

    Args:
        target: Final file path.

    Yields:
        Path to write to.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    # mkstemp creates 0600; outputs should get the mode an ordinary open() would give them.
    umask = os.umask(0)
    os.umask(umask)
    tmp_path.chmod(0o666 & ~umask)
    try:
        yield tmp_path
        os.replace(tmp_path, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()


def atomic_write_text(target: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``target`` atomically (UTF-8)."""
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")


def _existing_anchor(target: Path, *, option: str) -> Path:
    """The nearest existing folder on the way to ``target`` (UsageError if a file is in the
    way or the folder is not writable)."""
    anchor = target.parent
    while not anchor.exists() and anchor != anchor.parent:
        anchor = anchor.parent
    if not anchor.is_dir():
        raise UsageError(f"{option} {target}: {anchor} is a file, not a folder; choose another path")
    if not os.access(anchor, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {target}: cannot write in {anchor}; choose a writable folder")
    return anchor


def check_file_target(target: Path, *, option: str, example: str) -> Path:
    """Refuse (UsageError) an output file that is a folder or cannot be created; returns the
    folder its staging goes into."""
    if target.is_dir():
        raise UsageError(f"{option} {target} is a folder; give the file to write, e.g. "
                         f"{option} {target / example}")
    return _existing_anchor(target, option=option)


def check_folder_target(target: Path, *, option: str) -> Path:
    """Refuse (UsageError) an output folder that is a file or cannot be created; returns the
    folder its staging goes into."""
    if target.exists() and not target.is_dir():
        raise UsageError(f"{option} {target} is a file; give a folder to write into")
    return _existing_anchor(target, option=option)


InputPaths = Path | Sequence[Path] | None
"""What a command read: a path, several (split bags, cold starts), or nothing (a built-in
sample)."""


def _flat(inputs: Iterable[InputPaths]) -> list[Path]:
    out: list[Path] = []
    for item in inputs:
        if item is None:
            continue
        out.extend([Path(item)] if isinstance(item, (str, os.PathLike)) else map(Path, item))
    return out


def _overlap(output: Path, source: Path) -> str | None:
    """How ``output`` would write over ``source``: ``is`` (the same file or folder, links
    included), ``inside`` (in an input folder, a ROS2 bag), or None."""
    try:
        out, src = output.resolve(), source.resolve()
        if out == src or (out.exists() and src.exists() and os.path.samefile(out, src)):
            return "is"
    except OSError:
        return None
    return "inside" if src.is_dir() and out.is_relative_to(src) else None


def check_not_inputs(outputs: Iterable[tuple[str, Path | None]],
                     inputs: Iterable[InputPaths]) -> None:
    """Refuse (UsageError) an output that is one of the command's inputs (a recording, a bag
    folder, a rig file) or lies inside an input folder, before anything is read: a command
    never writes over what it reads.

    Args:
        outputs: (name in the messages, path or None to skip) of each output.
        inputs: The input paths (see ``InputPaths``).
    """
    sources = _flat(inputs)
    for name, path in outputs:
        if path is None:
            continue
        for src in sources:
            how = _overlap(path, src)
            if how == "is":
                raise UsageError(f"{name} {path} is the input {src}: an output never replaces "
                                 "an input; choose another path")
            if how == "inside":
                raise UsageError(f"{name} {path} is inside the input folder {src}: outputs "
                                 "never go into an input; choose a path outside it")


def check_targets(*targets: tuple[str, Path | None, str | None],
                  inputs: Iterable[InputPaths] = ()) -> None:
    """Check output targets in order, before the slow part of a command: each is (name in the
    messages, path or None to skip, example file name for a file target or None for a
    folder), see ``check_file_target`` / ``check_folder_target``; none may be one of
    ``inputs`` (``check_not_inputs``)."""
    check_not_inputs([(name, path) for name, path, _ in targets], inputs)
    for name, path, example in targets:
        if path is None:
            continue
        if example is None:
            check_folder_target(path, option=name)
        else:
            check_file_target(path, option=name, example=example)


class StagedOutputs:
    """Outputs written into hidden folders beside their targets, moved into place by ``commit``.

    A failed run (any exception inside the ``with`` block) removes the staging folders, so it
    leaves no new or changed file behind. ``file`` stages one file (an existing one is copied
    first when ``copy_existing``, e.g. a calibration that ``save_calibration`` merges into);
    ``folder`` stages files to be moved into a folder, keeping the folder's other files.
    """

    def __init__(self) -> None:
        self._items: list[tuple[Path, Path, bool]] = []  # (staging folder, target, is folder)

    def __enter__(self) -> StagedOutputs:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.discard()

    def _mkdtemp(self, target: Path, anchor: Path, *, option: str) -> Path:
        try:
            return Path(tempfile.mkdtemp(prefix=f".{target.name or 'out'}.", suffix=".tmp",
                                         dir=anchor))
        except OSError as exc:
            raise UsageError(f"{option} {target}: cannot write in {anchor} ({exc.strerror}); "
                             "choose a writable folder") from None

    def file(self, target: Path, *, option: str, example: str = "out",
             copy_existing: bool = False) -> Path:
        """Where to write the file that becomes ``target``."""
        anchor = check_file_target(target, option=option, example=example)
        staging = self._mkdtemp(target, anchor, option=option)
        self._items.append((staging, target, False))
        path = staging / target.name
        if copy_existing and target.is_file():
            shutil.copyfile(target, path)
        return path

    def folder(self, target: Path, *, option: str) -> Path:
        """The folder to write the files that go into ``target``."""
        anchor = check_folder_target(target, option=option)
        staging = self._mkdtemp(target, anchor, option=option)
        self._items.append((staging, target, True))
        return staging

    def folder_or_none(self, target: Path | None, *, option: str) -> Path | None:
        """``folder(target)``, or None when there is no target."""
        return None if target is None else self.folder(target, option=option)

    def commit_all(self, paths: Sequence[Path]) -> list[Path]:
        """``commit``, and the final places of ``paths``."""
        finals = self.finals(paths)
        self.commit()
        return finals

    def finals(self, paths: Sequence[Path]) -> list[Path]:
        """``final`` of each path."""
        return [self.final(p) for p in paths]

    def final(self, path: Path) -> Path:
        """The place a staged ``path`` goes to."""
        for staging, target, is_folder in self._items:
            if path.is_relative_to(staging):
                return target / path.relative_to(staging) if is_folder else target
        return path

    def commit(self) -> None:
        """Move every staged file into place (creating the missing folders)."""
        try:
            for staging, target, is_folder in self._items:
                if not is_folder:
                    if (staging / target.name).is_file():
                        target.parent.mkdir(parents=True, exist_ok=True)
                        os.replace(staging / target.name, target)
                    continue
                target.mkdir(parents=True, exist_ok=True)
                for src in sorted(p for p in staging.rglob("*") if p.is_file()):
                    dst = target / src.relative_to(staging)
                    dst.parent.mkdir(parents=True, exist_ok=True)
                    os.replace(src, dst)
        except OSError as exc:
            raise BiotacCalibError(f"cannot move the outputs into place: {exc}") from None
        finally:
            self.discard()

    def discard(self) -> None:
        """Remove the staging folders (and whatever is still in them)."""
        for staging, _, _ in self._items:
            shutil.rmtree(staging, ignore_errors=True)
        self._items = []


class StagedRunFolder:
    """A run folder written whole in a hidden staging folder beside it, then moved into place.

    Unlike ``StagedOutputs.folder`` (which merges into the folder), the run folder is replaced
    as a whole: with ``replace`` an existing one is moved aside, the new one renamed in and
    the old one removed, so files of an earlier run never mix with this one's. A failed run
    (an exception inside the ``with`` block) leaves the target as it was.
    """

    def __init__(self, target: Path, *, option: str, replace: bool) -> None:
        self.target = Path(target)
        if self.target.exists() and not replace:
            raise UsageError(f"{option} {self.target} exists; pass {param('force')} to replace "
                             "it, or choose a new folder")
        anchor = check_folder_target(self.target, option=option)
        try:
            self.staging = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.", suffix=".tmp",
                                                 dir=anchor))
        except OSError as exc:
            raise UsageError(f"{option} {self.target}: cannot write in {anchor} "
                             f"({exc.strerror}); choose a writable folder") from None
        self._done = False

    def __enter__(self) -> StagedRunFolder:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if not self._done:
            shutil.rmtree(self.staging, ignore_errors=True)

    def commit(self) -> Path:
        """Move the staged folder into place (replacing an existing one); returns the target."""
        self.target.parent.mkdir(parents=True, exist_ok=True)
        umask = os.umask(0)
        os.umask(umask)
        # mkdtemp made it private (0700); the run folder gets the permissions of any new one
        os.chmod(self.staging, 0o777 & ~umask)
        old: Path | None = None
        if self.target.exists():
            old = self.staging.with_name(self.staging.name + ".old")
            os.replace(self.target, old)
        os.replace(self.staging, self.target)
        self._done = True
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return self.target


def point_link(link: Path, target: Path) -> None:
    """Make ``link`` a relative symbolic link to ``target`` (replaced atomically); where links
    cannot be made, nothing happens (the run folder is what matters)."""
    tmp = link.with_name(f".{link.name}.{os.getpid()}.tmp")
    try:
        tmp.unlink(missing_ok=True)
        os.symlink(os.path.relpath(target, link.parent), tmp)
        os.replace(tmp, link)
    except OSError:
        tmp.unlink(missing_ok=True)
