"""Safe writes into an output folder: atomic files, and one run's results per folder.

Every file goes to a temporary file in the same folder, then ``os.replace``: a failed or
interrupted write (a full disk, Ctrl-C) leaves the earlier file intact, never a truncated one.
A command's files are all staged so until it completes (:meth:`OutputDir.finish`), and only then
renamed into place together: a command that fails or is interrupted part-way leaves the earlier
run's complete set as it was, never a mix of the two runs.

A folder keeps a manifest, :data:`MANIFEST`, of the files sins wrote there with their SHA-256. A
command refuses to overwrite a file that sins did not write, or that changed since it wrote it
(the user's edits), unless ``--force``; after a command, the files an earlier command wrote there
and this one did not are removed (only if unchanged: sins never deletes anything else), and
stderr says so.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

_TEMPORARY_NUMBERS = itertools.count()

#: The manifest of an output folder: ``{"files": {name: sha256}}`` of what sins wrote there.
MANIFEST = ".sins-run.json"


class OutputError(Exception):
    """An output folder cannot be used as asked: reported as one line, exit code 2."""


def atomic_write(path: str | os.PathLike[str], write: Callable[[Path], object]) -> Path:
    """Calls ``write(temporary)`` for a temporary path in the folder of ``path``, then renames it
    onto ``path``; on any failure the temporary file is removed and ``path`` is left as it was.
    Errors name ``path``, never the temporary file."""
    path = Path(path)
    tmp = _write_temporary(path, write)
    try:
        os.replace(tmp, path)
    except BaseException as e:
        _unlink(tmp)
        raise _naming(e, tmp, path) from None
    return path


def _temporary(path: Path) -> Path:
    # Same folder: os.replace is then a rename within one file system, which is atomic. The
    # process id and a counter keep two writers (processes, threads) of one file apart.
    return path.with_name(f".{path.name}.{os.getpid()}.{next(_TEMPORARY_NUMBERS)}.tmp")


def _write_temporary(path: Path, write: Callable[[Path], object]) -> Path:
    """``write(temporary)`` for a new temporary path beside ``path``, returned; on a failure it is
    removed and the error names ``path``."""
    tmp = _temporary(path)
    try:
        write(tmp)
    except BaseException as e:
        _unlink(tmp)
        raise _naming(e, tmp, path) from None
    return tmp


def _unlink(path: Path) -> None:
    try:
        path.unlink()
    except OSError:
        pass


def _naming(error: BaseException, tmp: Path, path: Path) -> BaseException:
    """``error`` about the file being written, ``path``, where it names the temporary file (a full
    disk or a file-size limit fails the write to the temporary file)."""
    if isinstance(error, OSError) and error.filename is not None and str(error.filename) == str(tmp):
        try:
            return type(error)(error.errno, error.strerror, str(path))
        except TypeError:  # pragma: no cover - an OSError subclass with other arguments
            return error
    if isinstance(error, Exception) and len(error.args) == 1 and str(tmp) in str(error.args[0]):
        try:
            return type(error)(str(error.args[0]).replace(str(tmp), str(path)))
        except TypeError:  # pragma: no cover - an exception type with other arguments
            return error
    return error


@contextlib.contextmanager
def _interrupts_deferred() -> Iterator[None]:
    """Ctrl-C held back until the block is done (then raised): the block's renames land together.
    Only the main thread can set a signal handler; elsewhere the block runs as it is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda number, frame: caught.append(number))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous if previous is not None else signal.default_int_handler)
    if caught:
        raise KeyboardInterrupt


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Writes ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def text_sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


class OutputDir:
    """The output folder of one command: checks before the run, stages every file it writes
    (under a temporary name beside its own), and at :meth:`finish` renames them into place,
    records them and clears the earlier run's leftovers. A command that fails or is interrupted
    before :meth:`finish` leaves the folder as it was: :func:`discard_unfinished` (the command
    line calls it on every exit) removes what it staged.

    ``inputs`` are files this command reads (the scenario, the requirements): never removed even
    when an earlier command wrote them."""

    #: The folders of commands not finished yet, whose staged files :func:`discard_unfinished` removes.
    unfinished: list[OutputDir] = []

    def __init__(self, out: Path, *, force: bool = False, inputs: Iterable[Path] = ()) -> None:
        self.out = Path(out)
        self.force = force
        self.inputs = {_resolved(p) for p in inputs}
        if self.out.exists() and not self.out.is_dir():
            raise OutputError(f"--out {self.out} names a file; --out must be a folder (created if missing)")
        self.out.mkdir(parents=True, exist_ok=True)
        self.previous = self._read_manifest()
        self.written: dict[str, str] = {}
        #: name -> (its staged temporary file, the file's SHA-256), in the order written.
        self.staged: dict[str, tuple[Path, str]] = {}
        OutputDir.unfinished.append(self)

    def _read_manifest(self) -> dict[str, str]:
        path = self.out / MANIFEST
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            files = data["files"]
            return {str(k): str(v) for k, v in files.items() if isinstance(v, str)}
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return {}  # none, or unreadable: no file counts as written by sins

    def path(self, name: str) -> Path:
        return self.out / name

    def check(self, names: Iterable[str], contents: dict[str, str] | None = None) -> None:
        """Refuses (before anything runs) to overwrite a file among ``names`` that sins did not
        write here, or that changed since, unless ``force``; a file holding exactly the text
        ``contents[name]`` it would get is no loss and passes."""
        if self.force:
            return
        contents = contents or {}
        for name in names:
            path = self.out / name
            if not path.exists():
                continue
            if path.is_dir():
                raise OutputError(f"{path} is a folder; sins would write a file there")
            digest = file_sha256(path)
            if self.previous.get(name) == digest:
                continue
            if name in contents and text_sha256(contents[name]) == digest:
                continue
            why = "changed since sins wrote it" if name in self.previous else "not written by sins"
            raise OutputError(
                f"{path} exists ({why}); sins will not overwrite it: pass --force, or choose another --out"
            )

    def write(self, name: str, write: Callable[[Path], object]) -> Path:
        """``write(temporary path)``, staged to replace ``out/name`` at :meth:`finish`; returns
        ``out/name``."""
        target = self.out / name
        tmp = _write_temporary(target, write)
        digest = file_sha256(tmp)
        earlier = self.staged.pop(name, None)
        if earlier is not None:
            _unlink(earlier[0])
        self.staged[name] = (tmp, digest)
        return target

    def discard(self) -> None:
        """Removes the staged files: the folder stays as the earlier run left it."""
        for tmp, _ in self.staged.values():
            _unlink(tmp)
        self.staged.clear()
        if self in OutputDir.unfinished:
            OutputDir.unfinished.remove(self)

    def _save_manifest(self, files: dict[str, str]) -> None:
        manifest = {"written_by": "sins", "files": files}
        atomic_write_text(self.out / MANIFEST, json.dumps(manifest, indent=2, sort_keys=True) + "\n")

    def write_text(self, name: str, text: str) -> Path:
        return self.write(name, lambda tmp: tmp.write_text(text, encoding="utf-8"))

    def finish(self, stream: Any = None, *, keep_earlier: bool = False) -> list[Path]:
        """Renames the staged files into place, removes the files an earlier command wrote here
        that this one did not (unless changed since, an input of this command, or
        ``keep_earlier``: an interrupted run keeps the earlier complete results beside its own),
        says so on ``stream`` (stderr), and writes the manifest. Returns the removed paths. Ctrl-C
        meanwhile waits until it is done."""
        stream = sys.stderr if stream is None else stream
        removed: list[Path] = []
        with _interrupts_deferred():
            try:
                for name, (tmp, digest) in list(self.staged.items()):
                    try:
                        os.replace(tmp, self.out / name)
                    except BaseException as e:
                        raise _naming(e, tmp, self.out / name) from None
                    del self.staged[name]
                    self.written[name] = digest
            except BaseException:
                # The files renamed so far are sins's: recorded (if the folder still takes a
                # write), so the next run may replace them.
                if self.written:
                    with contextlib.suppress(OSError):
                        self._save_manifest({**self.previous, **self.written})
                self.discard()
                raise
            files = dict(self.written)
            for name, digest in sorted(self.previous.items()):
                if name in self.written:
                    continue
                path = self.out / name
                if not path.is_file():
                    continue
                if keep_earlier or _resolved(path) in self.inputs:
                    files[name] = digest  # still sins's: kept
                    continue
                if file_sha256(path) != digest:
                    print(f"sins: note: kept {path} from an earlier run: it changed since sins wrote it", file=stream)
                    continue
                path.unlink()
                removed.append(path)
            self._save_manifest(files)
            self.discard()
        if removed:
            shown = ", ".join(p.name for p in removed)
            print(
                f"sins: removed the earlier run's {shown} from {self.out} (one run's results per folder)", file=stream
            )
        return removed


def discard_unfinished() -> None:
    """Removes the staged files of every command that did not finish (it failed or was
    interrupted): their folders stay as the earlier runs left them."""
    for od in list(OutputDir.unfinished):
        od.discard()


def _resolved(path: Path) -> Path:
    try:
        return Path(path).resolve()
    except OSError:
        return Path(os.path.abspath(path))
