"""Safe writes into an output folder: atomic files, and one run's results per folder.

Every file goes to a temporary file in the same folder, then ``os.replace``: a failed or
interrupted write (a full disk, Ctrl-C) leaves the earlier file intact, never a truncated one.

A folder keeps a manifest, :data:`MANIFEST`, of the files sins wrote there with their SHA-256. A
command refuses to overwrite a file that sins did not write, or that changed since it wrote it
(the user's edits), unless ``--force``; after a command, the files an earlier command wrote there
and this one did not are removed (only if unchanged: sins never deletes anything else), and
stderr says so.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

_TEMPORARY_NUMBERS = itertools.count()

#: The manifest of an output folder: ``{"files": {name: sha256}}`` of what sins wrote there.
MANIFEST = ".sins-run.json"


class OutputError(Exception):
    """An output folder cannot be used as asked: reported as one line, exit code 2."""


def atomic_write(path: str | os.PathLike[str], write: Callable[[Path], object]) -> Path:
    """Calls ``write(temporary)`` for a temporary path in the folder of ``path``, then renames it
    onto ``path``; on any failure the temporary file is removed and ``path`` is left as it was."""
    path = Path(path)
    # Same folder: os.replace is then a rename within one file system, which is atomic. The
    # process id and a counter keep two writers (processes, threads) of one file apart.
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{next(_TEMPORARY_NUMBERS)}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise
    return path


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
    """The output folder of one command: checks before the run, writes atomically, records what
    it wrote, and clears the earlier run's leftovers at :meth:`finish`.

    ``inputs`` are files this command reads (the scenario, the requirements): never removed even
    when an earlier command wrote them."""

    def __init__(self, out: Path, *, force: bool = False, inputs: Iterable[Path] = ()) -> None:
        self.out = Path(out)
        self.force = force
        self.inputs = {_resolved(p) for p in inputs}
        if self.out.exists() and not self.out.is_dir():
            raise OutputError(f"--out {self.out} names a file; --out must be a folder (created if missing)")
        self.out.mkdir(parents=True, exist_ok=True)
        self.previous = self._read_manifest()
        self.written: dict[str, str] = {}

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
        """``write(temporary path)``, then renamed onto ``out/name``, and recorded."""
        path = atomic_write(self.out / name, write)
        self.written[name] = file_sha256(path)
        # Recorded at once, so that a later failure of this command does not leave a file that
        # sins wrote looking like the user's to the next one.
        self._save_manifest({**self.previous, **self.written})
        return path

    def _save_manifest(self, files: dict[str, str]) -> None:
        manifest = {"written_by": "sins", "files": files}
        atomic_write_text(self.out / MANIFEST, json.dumps(manifest, indent=2, sort_keys=True) + "\n")

    def write_text(self, name: str, text: str) -> Path:
        return self.write(name, lambda tmp: tmp.write_text(text, encoding="utf-8"))

    def finish(self, stream: Any = None) -> list[Path]:
        """Removes the files an earlier command wrote here that this one did not (unless changed
        since, or an input of this command), says so on ``stream`` (stderr), and writes the
        manifest. Returns the removed paths."""
        stream = sys.stderr if stream is None else stream
        removed: list[Path] = []
        files = dict(self.written)
        for name, digest in sorted(self.previous.items()):
            if name in self.written:
                continue
            path = self.out / name
            if not path.is_file():
                continue
            if _resolved(path) in self.inputs:
                files[name] = digest  # still sins's, kept because this command read it
                continue
            if file_sha256(path) != digest:
                print(f"sins: note: kept {path} from an earlier run: it changed since sins wrote it", file=stream)
                continue
            path.unlink()
            removed.append(path)
        if removed:
            shown = ", ".join(p.name for p in removed)
            print(
                f"sins: removed the earlier run's {shown} from {self.out} (one run's results per folder)", file=stream
            )
        self._save_manifest(files)
        return removed


def _resolved(path: Path) -> Path:
    try:
        return Path(path).resolve()
    except OSError:
        return Path(os.path.abspath(path))
