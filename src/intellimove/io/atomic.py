"""Write files and directories so that a crash never leaves half an output behind.

Three ways to write, each durable (data ``fsync``-ed before the rename that publishes it,
the folder ``fsync``-ed after it) and each cleaning what killed runs left behind:

* :func:`atomic_file` -- one file: a hidden temporary file renamed onto the path.
* :func:`atomic_directory` -- a new directory: built under a hidden name, renamed in once.
* :func:`replace_files` -- a group of files in a folder published by one *commit file* that
  names them (a map_server ``map.yaml`` naming its image; a bundle's ``map.yaml`` whose
  image name also selects the bundle's ``rooms.png`` and ``semantic.json``). The new files
  are first written under hidden version names (``.map.v-<16 hex>.pgm``), the commit file is
  replaced to name them (the commit point), then the files are linked to their usual names
  and the commit file is replaced once more to name those. At every moment the commit file
  names a complete set of files, old or new. ``docs/errors.md`` ("Writing files") has the
  protocol.

:func:`check_output_path` is the check the CLI runs on every output path before any work.
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import IO, Any

from ..core.errors import IntelliMoveError

#: Hidden version names: ``.<stem>.v-<16 hex digits><suffix>`` next to the usual name.
_VERSION = re.compile(r"^\.(?P<stem>.+)\.v-(?P<token>[0-9a-f]{16})(?P<suffix>\.[A-Za-z0-9]+)?$")


class OutputPathError(IntelliMoveError):
    """An output path cannot be written: its folder is missing or a file, or it is a directory."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def fsync_directory(path: str | os.PathLike) -> None:
    """Make the entries of directory ``path`` (renames, new files) durable; a no-op where
    directories cannot be opened (Windows)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:  # some file systems refuse fsync on directories; nothing more can be done
        pass
    finally:
        os.close(fd)


def _fsync_handle(handle: IO[Any]) -> None:
    handle.flush()
    os.fsync(handle.fileno())


def _temp_pattern(name: str) -> re.Pattern[str]:
    """Names :func:`atomic_file` and :func:`atomic_directory` give their temporary files
    (``tempfile``'s 8 random characters) and the ``.old`` copies of earlier versions."""
    return re.compile(rf"^\.{re.escape(name)}\.[a-z0-9_]{{8}}\.(tmp|old)$")


def clean_leftovers(folder: str | os.PathLike, names: Iterable[str], *, versions_of: Iterable[str] = ()) -> list[Path]:
    """Remove what killed writes of ``names`` in ``folder`` left behind: hidden temporary
    files and directories (``.NAME.xxxxxxxx.tmp``, ``.NAME.xxxxxxxx.old``) and, for the
    names in ``versions_of``, hidden version files (``.STEM.v-<hex>.EXT``, any EXT). Returns
    what was removed. Only call it once nothing committed names a version any more."""
    folder = Path(folder)
    temps = [_temp_pattern(n) for n in names]
    stems = {Path(n).stem for n in versions_of}
    removed: list[Path] = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        version = _VERSION.match(entry.name)
        ours = any(p.match(entry.name) for p in temps) or (version is not None and version["stem"] in stems)
        if not ours:
            continue
        target = Path(entry.path)
        with contextlib.suppress(OSError):
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(target)
            else:
                target.unlink()
            removed.append(target)
    if removed:
        fsync_directory(folder)
    return removed


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike, mode: str = "wb") -> Iterator[Any]:
    """Open a temporary file next to ``path``; on success ``fsync`` it, rename it onto
    ``path`` and ``fsync`` the folder. Temporary files of killed earlier writes of ``path``
    are removed after the rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode) as handle:
            yield handle
            _fsync_handle(handle)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give what open() would
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    fsync_directory(path.parent)
    clean_leftovers(path.parent, [path.name])


def write_file(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` with :func:`atomic_file`; returns ``path``."""
    with atomic_file(path) as handle:
        handle.write(data)
    return Path(path)


def _fsync_tree(root: Path) -> None:
    for folder, _dirs, files in os.walk(root):
        for name in files:
            fd = os.open(os.path.join(folder, name), os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        fsync_directory(folder)


@contextlib.contextmanager
def atomic_directory(path: str | os.PathLike, *, fresh: bool = False) -> Iterator[Path]:
    """Yield an empty temporary directory; on success it is ``fsync``-ed and renamed onto
    ``path``, which must not exist (or be an empty directory): one rename publishes it.

    Replacing a directory that holds files cannot be done with one rename; bundles do it
    file by file with :func:`replace_files`. With ``fresh`` the yielded path does not exist
    yet and has ``path``'s name (inside a temporary folder next to ``path``): for writers
    that make their folder themselves and name files after it (rosbag2).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    work = tmp / path.name if fresh else tmp
    try:
        yield work
        os.chmod(work, 0o777 & ~_umask())
        for child in work.rglob("*"):
            if child.is_file():
                os.chmod(child, 0o666 & ~_umask())
        _fsync_tree(work)
        if path.exists() and not (path.is_dir() and not any(path.iterdir())):
            raise OutputPathError(f"{path}: exists; refusing to replace it with a new directory")
        os.replace(work, path)
        fsync_directory(path.parent)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    clean_leftovers(path.parent, [path.name])


def version_name(name: str, token: str) -> str:
    """The hidden version name of file ``name`` for write ``token`` (16 hex digits):
    ``map.pgm`` -> ``.map.v-<token>.pgm``."""
    p = Path(name)
    return f".{p.stem}.v-{token}{p.suffix}"


def version_token(name: str) -> str | None:
    """The write token of a hidden version name, or None for any other name."""
    m = _VERSION.match(Path(name).name)
    return None if m is None else m["token"]


def _publish(source: Path, target: Path) -> None:
    """Make ``target`` hold ``source``'s bytes in one rename: a hard link (or, where links
    are not possible, an ``fsync``-ed copy) under a temporary name, renamed onto ``target``."""
    tmp = target.with_name(f".{target.name}.{secrets.token_hex(4)}.tmp")
    try:
        try:
            os.link(source, tmp)
        except OSError:
            with source.open("rb") as src, tmp.open("xb") as dst:
                shutil.copyfileobj(src, dst)
                _fsync_handle(dst)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def replace_files(folder: str | os.PathLike, commit: str, files: Mapping[str, bytes],
                  commit_text: Callable[[Mapping[str, str]], bytes], *, drop: Iterable[str] = ()) -> None:
    """Replace the files ``files`` (name -> content) in ``folder`` together, published by
    the commit file ``commit`` whose content ``commit_text(names)`` names them (``names``
    maps each usual name to the name the file has at that moment).

    If ``commit`` exists, the new files are written (and ``fsync``-ed) under hidden version
    names, the commit file is replaced to name them -- the one commit point --, the files are
    linked to their usual names and the commit file is replaced once more to name those. A
    crash at any step leaves the commit file naming a complete set, old or new. If ``commit``
    does not exist yet, the files are written under their usual names and the commit file last.
    On success the files named in ``drop`` (what the old commit file named and the new one
    does not), the hidden versions and the temporary files of earlier killed writes are removed.
    """
    folder = Path(folder)
    commit_path = folder / commit
    usual = {name: name for name in files}
    if not commit_path.exists():
        for name, data in files.items():
            write_file(folder / name, data)
        write_file(commit_path, commit_text(usual))
    else:
        token = secrets.token_hex(8)
        versions = {name: version_name(name, token) for name in files}
        committed = False
        try:
            for name, data in files.items():
                with (folder / versions[name]).open("xb") as handle:
                    handle.write(data)
                    _fsync_handle(handle)
            fsync_directory(folder)
            write_file(commit_path, commit_text(versions))
            committed = True
            for name in files:
                _publish(folder / versions[name], folder / name)
            fsync_directory(folder)
            write_file(commit_path, commit_text(usual))
        except BaseException:
            if not committed:  # the new versions are named by nothing: remove them
                for version in versions.values():
                    with contextlib.suppress(OSError):
                        (folder / version).unlink()
            raise
    for name in set(drop) - set(files) - {commit}:
        with contextlib.suppress(FileNotFoundError, IsADirectoryError, PermissionError):
            (folder / name).unlink()
    clean_leftovers(folder, [commit, *files], versions_of=files)


def check_output_path(path: str | os.PathLike, what: str, *, directory: bool = False,
                      make_parents: bool = False) -> Path:
    """Check, before any work, that ``path`` can be written as the output ``what`` (e.g.
    ``"-o/--output"``); raises :class:`OutputPathError` naming the path otherwise.

    A file output must not be an existing directory; a ``directory`` output must not be an
    existing file. Its folder must exist and be a directory; with ``make_parents`` (for
    writers that create missing folders) the nearest existing ancestor must be a directory.
    Nothing is created.
    """
    path = Path(path)
    if directory:
        if path.exists() and not path.is_dir():
            raise OutputPathError(f"{path}: {what} must be a directory, but a file of that name exists")
    elif path.is_dir():
        raise OutputPathError(f"{path}: {what} is an existing directory; give a file name")
    parent = path.parent
    if not make_parents:
        if not parent.exists():
            raise OutputPathError(f"{path}: {what}: folder {parent} does not exist")
        if not parent.is_dir():
            raise OutputPathError(f"{path}: {what}: {parent} is not a folder")
        return path
    ancestor = parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if ancestor.exists() and not ancestor.is_dir():
        raise OutputPathError(f"{path}: {what}: {ancestor} is not a folder")
    return path
