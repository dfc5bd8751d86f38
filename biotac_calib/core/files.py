"""Atomic output: write beside the target under a temporary name, move into place on success.

``atomic_path`` does it for one file; ``StagedOutputs`` for every output of a command, so a
run that fails late (a plot, a lab export) leaves no new or changed file behind.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from types import TracebackType

from biotac_calib.core.errors import BiotacCalibError, UsageError, param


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
    except OSError as exc:
        if exc.filename is not None:
            raise
        # a write through an open file names none ("File too large", "No space left")
        raise OSError(exc.errno, exc.strerror or str(exc), str(target)) from exc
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
                  inputs: Iterable[InputPaths] = (), runs: Mapping[str, str] | None = None,
                  force: bool = False) -> None:
    """Check output targets in order, before the slow part of a command: each is (name in the
    messages, path or None to skip, example file name for a file target or None for a
    folder), see ``check_file_target`` / ``check_folder_target``; none may be one of
    ``inputs`` (``check_not_inputs``). A folder named in ``runs`` (name -> the kind of run
    saved there) must not hold another kind of run unless ``force`` (``check_run_folder``)."""
    check_not_inputs([(name, path) for name, path, _ in targets], inputs)
    for name, path, example in targets:
        if path is None:
            continue
        if example is None:
            check_folder_target(path, option=name)
            if runs and name in runs:
                check_run_folder(path, kind=runs[name], option=name, force=force)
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
        staged = Path(exc.filename) if isinstance(exc, OSError) and isinstance(
            exc.filename, str) else None
        final = None if staged is None else self.final(staged)
        self.discard()
        if isinstance(exc, OSError) and final is not None and final != staged:
            # name the output the user asked for, not its staging copy (removed by now)
            raise OSError(exc.errno, exc.strerror, str(final)) from exc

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


OwnsFile = Callable[[Path], bool]
"""Whether a file (its path relative to a run folder, POSIX) is one the run writes."""


def _holds(folder: Path, path: Path) -> bool:
    """Whether ``path`` is ``folder`` or lies inside it (links resolved)."""
    try:
        return path.resolve().is_relative_to(folder.resolve())
    except OSError:
        return False


class StagedRunFolder:
    """A run folder written whole in a hidden staging folder beside it, then moved into place.

    Unlike ``StagedOutputs.folder`` (which merges into the folder), the run folder is claimed
    as a whole by one ``rename``: it succeeds only where the target is missing or an empty
    folder, so two runs can never write into one folder. With ``replace`` an existing run
    folder of ``kind`` is replaced, but only when every file in it is one the run writes
    (``owns``): anything else, an input inside it, or the working folder is refused at
    construction, before any work, naming what would be lost. With ``unique`` (a default
    name the user did not choose) a taken name gets the next free ``-2``, ``-3`` ... suffix at
    the final move. A failed run (an exception inside the ``with`` block) leaves the target
    as it was.
    """

    def __init__(self, target: Path, *, option: str, replace: bool, kind: str, owns: OwnsFile,
                 inputs: Iterable[InputPaths] = (), unique: bool = False) -> None:
        target = Path(target)
        # a link to a run folder (reports/latest) replaces the folder it points to, not itself
        self.target = target.resolve() if target.is_symlink() else target
        self.option, self.kind, self._owns, self._unique = option, kind, owns, unique
        self._replace = False
        self.notes: list[str] = []
        cwd = Path.cwd()
        if self.target.exists() and _holds(self.target, cwd):
            raise UsageError(f"{option} {target} is the working folder or holds it; a run "
                             "folder is replaced whole, so choose a new folder beside it")
        for src in _flat(inputs):
            if src.exists() and _holds(self.target, src):
                raise UsageError(f"{option} {target} holds the input {src}; a run folder is "
                                 "replaced whole, so choose a folder that holds no input")
        if not unique and self.target.is_dir() and any(self.target.iterdir()):
            if not replace:
                raise UsageError(f"{option} {target} exists; pass {param('force')} to replace "
                                 "it, or choose a new folder")
            self._check_replaceable(self.target)
            self._replace = True
        anchor = check_folder_target(self.target, option=option)
        try:
            self.staging = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.", suffix=".tmp",
                                                 dir=anchor))
        except OSError as exc:
            raise UsageError(f"{option} {target}: cannot write in {anchor} "
                             f"({exc.strerror}); choose a writable folder") from None
        self._done = False

    def _check_replaceable(self, folder: Path) -> None:
        """Refuse (UsageError) replacing ``folder`` unless it is a ``kind`` run whose every file
        the run writes and every folder can be emptied."""
        opts = folder / "options.yaml"
        found = _run_kind(opts)
        if found != self.kind:
            what = (f"holds a {found!r} run" if found else "is not a run folder (it has no "
                    "options.yaml of a biotac-calib run)")
            raise UsageError(f"{self.option} {folder} {what}; {param('force')} replaces only a "
                             f"{self.kind} run folder, so choose a new folder")
        for path in sorted(folder.rglob("*")):
            rel = path.relative_to(folder)
            if path.is_symlink() or (not path.is_dir() and not self._owns(rel)):
                raise UsageError(f"{self.option} {folder}: replacing it would delete {path}, "
                                 f"which a {self.kind} run does not write; move it away or "
                                 "choose a new folder")
            if path.is_dir() and not os.access(path, os.W_OK | os.X_OK):
                raise UsageError(f"{self.option} {folder}: cannot empty {path} (not writable); "
                                 "choose a new folder")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise UsageError(f"{self.option} {folder}: cannot empty it (not writable); choose "
                             "a new folder")

    def __enter__(self) -> StagedRunFolder:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if not self._done:
            shutil.rmtree(self.staging, ignore_errors=True)

    def _claim(self, target: Path) -> bool:
        """Rename the staging folder to ``target``: True, or False when it is taken (exists
        and is not empty: another run got there first)."""
        try:
            os.rename(self.staging, target)  # atomic; replaces only a missing or empty folder
        except OSError as exc:
            if target.exists():
                return False
            raise BiotacCalibError(f"cannot move the run folder into {target}: "
                                   f"{exc.strerror}") from None
        return True

    def commit(self) -> Path:
        """Move the staged folder into place; returns where it went (``target``, or with
        ``unique`` the next free name)."""
        self.target.parent.mkdir(parents=True, exist_ok=True)
        umask = os.umask(0)
        os.umask(umask)
        # mkdtemp made it private (0700); the run folder gets the permissions of any new one
        os.chmod(self.staging, 0o777 & ~umask)
        replacing = self._replace and self.target.is_dir()
        final = self._replace_run() if replacing else self._claim_free()
        self._done = True
        return final

    def _claim_free(self) -> Path:
        candidates = [self.target]
        if self._unique:
            candidates += [self.target.with_name(f"{self.target.name}-{i}") for i in range(2, 100)]
        for cand in candidates:
            if self._claim(cand):
                return cand
        raise BiotacCalibError(f"{self.option} {self.target} was written by another run while "
                               f"this one ran; pass {param('force')} to replace it, or choose "
                               "a new folder (nothing was written)")

    def _replace_run(self) -> Path:
        """Move the old run aside, this one in, then delete the old run's own files only."""
        self._check_replaceable(self.target)  # again: files may have appeared during the run
        old = self.staging.with_name(self.staging.name + ".old")
        os.rename(self.target, old)
        try:
            os.rename(self.staging, self.target)
        except OSError as exc:
            os.rename(old, self.target)
            raise BiotacCalibError(f"cannot move the run folder into {self.target}: "
                                   f"{exc.strerror}") from None
        self._remove_old(old)
        return self.target

    def _remove_old(self, old: Path) -> None:
        for path in sorted(old.rglob("*"), key=lambda p: len(p.parts), reverse=True):
            with contextlib.suppress(OSError):
                if path.is_dir() and not path.is_symlink():
                    path.rmdir()
                elif self._owns(path.relative_to(old)):
                    path.unlink()
        with contextlib.suppress(OSError):
            old.rmdir()
        if old.exists():
            self.notes.append(f"the replaced run's folder {old} could not be emptied (a file "
                              "was added during the run, or removing failed); it is kept, "
                              "look inside and remove it by hand")


def _run_kind(options_file: Path) -> str | None:
    """The ``kind`` in a biotac-calib ``options.yaml`` (None: missing, unreadable, not ours)."""
    import yaml

    from biotac_calib.core.yamlio import load_yaml

    try:
        if options_file.stat().st_size > 1 << 20:
            return None
        doc = load_yaml(options_file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return None
    if not isinstance(doc, dict) or doc.get("tool") != "biotac-calib":
        return None
    kind = doc.get("kind")
    return kind if isinstance(kind, str) else None


def check_run_folder(folder: Path | None, *, kind: str, option: str, force: bool) -> None:
    """Refuse (UsageError) writing a ``kind`` run into a folder that holds another kind of run
    (unless ``force``) or an ``options.yaml`` / ``results.npz`` biotac-calib did not write
    (always): the run's files would replace them."""
    if folder is None or not folder.is_dir():
        return
    opts, npz = folder / "options.yaml", folder / "results.npz"
    found = _run_kind(opts)
    if (opts.exists() or npz.exists()) and found is None:
        name = opts if opts.exists() else npz
        raise UsageError(f"{option} {folder}: {name} is not a file of a biotac-calib run; the "
                         "run would replace it, so choose another folder")
    if found is not None and found != kind and not force:
        raise UsageError(f"{option} {folder} holds a {found!r} run; writing a {kind} run there "
                         f"replaces its results.npz and options.yaml: choose another folder, or "
                         f"pass {param('force')}")


def point_link(link: Path, target: Path) -> str | None:
    """Make ``link`` a relative symbolic link to ``target`` (replaced atomically), unless
    ``link`` is a file or folder of the user's: then nothing happens and a note says so.
    Where links cannot be made, nothing happens (the run folder is what matters)."""
    if link.exists() and not link.is_symlink():
        return (f"{link} is not a link biotac-calib made; left as it is (the run is "
                f"{target})")
    tmp = link.with_name(f".{link.name}.{os.getpid()}.tmp")
    try:
        tmp.unlink(missing_ok=True)
        os.symlink(os.path.relpath(target, link.parent), tmp)
        os.replace(tmp, link)
    except OSError:
        tmp.unlink(missing_ok=True)
    return None
