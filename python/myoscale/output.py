"""Results folders whose files appear whole or not at all, with the manifest written last.

Every results folder myoscale writes (the demo, studies, the pipeline, RVE sweeps) goes
through :class:`ResultsFolder`:

* the location is checked before any work is done (:func:`check_output_folder`): not a
  file, no file in its path, writable (``os.access`` and a real temporary file), no
  output name taken by a folder. Missing parents are created, like ``mkdir -p``.
* each file is written to a temporary name in the same folder (``.<name>.<random>.part``),
  flushed, fsync'ed and then ``os.replace``'d onto its final name, so a reader (or a
  killed process) never sees a truncated or header-only file under the final name.
* on opening, a stale ``manifest.json`` from an earlier run is removed before the first
  write (and stale temporary files of killed runs are swept);
* ``manifest.json`` (files with sizes and SHA-256, myoscale version, UTC time, command,
  status) is written last, so **a folder with a manifest is complete**: every file it
  lists is there, whole, with the listed checksum.

    with ResultsFolder("out", names=["a.json", "a.png"]) as folder:   # checks, no manifest
        folder.write_json("a.json", {"x": 1})
        folder.write_figure("a.png", fig)
    # leaving the block without an exception writes out/manifest.json

An exception inside the block leaves the files written so far (each one whole) and no
manifest.
"""
from __future__ import annotations

import csv
import datetime
import hashlib
import io
import json
import os
import re
import sys
import tempfile
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence

import numpy as np

from .errors import InputError

__all__ = ["ResultsFolder", "OutputLocationError", "check_output_folder", "verify_folder", "write_atomic",
           "MANIFEST", "MANIFEST_FORMAT"]

MANIFEST = "manifest.json"
MANIFEST_FORMAT = "myoscale-results/1"
_PART_SUFFIX = ".part"
_PART_RE = re.compile(r"^\..+\.[a-z0-9_]{8}" + re.escape(_PART_SUFFIX) + "$")


class OutputLocationError(InputError):
    """The output folder cannot be used (a file in the way, not writable, a name taken by a folder).

    A usage error: raised before any computation, the CLI reports it with exit status 2.
    """


def _check_name(name: str) -> str:
    if not isinstance(name, str) or not name or name in (".", "..") or os.sep in name \
            or (os.altsep and os.altsep in name) or name.startswith(".") or "\0" in name:
        raise InputError(f"output file name {name!r} must be a plain, non-hidden file name (no folders)")
    return name


def check_output_folder(path, names: Iterable[str] = ()) -> str:
    """Check that `path` can hold the output files `names`; return it as an absolute path.

    Nothing is created (a temporary probe file is created and removed). Raises
    OutputLocationError naming the problem when `path` is a file, a file sits in its path,
    the folder (or, if it does not exist yet, its nearest existing parent, in which the
    missing folders would be created) is not writable, or one of `names` (or the manifest)
    is taken by a folder.
    """
    if not isinstance(path, (str, os.PathLike)) or not os.fspath(path):
        raise OutputLocationError(f"output folder must be a non-empty path, got {path!r}")
    path = os.path.abspath(os.fspath(path))
    names = [_check_name(n) for n in names]
    if os.path.lexists(path) and not os.path.isdir(path):
        raise OutputLocationError(f"output folder {path!r} exists and is not a folder")
    existing = path
    while not os.path.lexists(existing):
        existing = os.path.dirname(existing)
    if not os.path.isdir(existing):
        raise OutputLocationError(f"cannot create output folder {path!r}: {existing!r} is a file, not a folder")
    what = "output folder" if existing == path else f"parent folder {existing!r} of the output folder"
    if not os.access(existing, os.W_OK | os.X_OK):
        raise OutputLocationError(f"{what} {path!r} is not writable" if existing == path
                                  else f"cannot create output folder {path!r}: {what} is not writable")
    try:  # os.access does not know read-only mounts, ACLs, ...: really create a file
        fd, probe = tempfile.mkstemp(dir=existing, prefix=".myoscale-probe-")
        os.close(fd)
        os.remove(probe)
    except OSError as exc:
        raise OutputLocationError(f"cannot write into {what} {path!r}: {exc.strerror or exc}") from None
    if existing == path:
        for name in names + [MANIFEST]:
            target = os.path.join(path, name)
            if os.path.isdir(target):
                raise OutputLocationError(f"cannot write output file {target!r}: a folder of that name exists")
    return path


def _file_mode() -> int:
    """0o666 less the umask: the mode open() would give (mkstemp's files are 0o600)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def _fsync_dir(path: str) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_atomic(path, writer: Callable[[str], None], mode: Optional[int] = None) -> tuple:
    """Write one file whole or not at all: ``writer(tmp)`` fills a temporary file beside `path`
    (``.<name>.<random>.part``), which is fsync'ed and moved onto `path` with ``os.replace``.

    On any exception (or KeyboardInterrupt) the temporary file is removed and `path` is left
    untouched. For single files outside a :class:`ResultsFolder` (no manifest); inside one use
    :meth:`ResultsFolder.write_with`. Returns ``(bytes, sha256 hex digest)`` of the file.
    """
    if not isinstance(path, (str, os.PathLike)) or not os.fspath(path):
        raise InputError(f"path must be a non-empty file path, got {path!r}")
    final = os.path.abspath(os.fspath(path))
    folder, name = os.path.split(final)
    if not os.path.isdir(folder):
        raise OutputLocationError(f"cannot write {final!r}: the folder {folder!r} does not exist")
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=_PART_SUFFIX)
    os.close(fd)
    try:
        writer(tmp)
        digest, size = hashlib.sha256(), 0
        with open(tmp, "rb+") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                digest.update(block)
                size += len(block)
            os.fsync(fh.fileno())
        os.chmod(tmp, _file_mode() if mode is None else mode)
        if os.path.isdir(final):
            raise OutputLocationError(f"cannot write output file {final!r}: a folder of that name exists")
        os.replace(tmp, final)
    except BaseException:
        try:
            os.remove(tmp)
        except OSError:
            pass
        raise
    return size, digest.hexdigest()


class _ClosedOnSuccess:
    """A context manager that calls ``self.close()`` when its block ends without an exception
    (a results folder's manifest, a series' .pvd: written only after everything they list)."""

    _closed = False

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None and not self._closed:
            self.close()
        return False


class ResultsFolder(_ClosedOnSuccess):
    """A results folder written atomically file by file, manifest last (see the module docstring).

    Parameters
    ----------
    path : the folder (created with missing parents).
    names : the file names that will be written, checked up front (a folder in the way is
        reported before any work); writing other names is allowed too.
    command : recorded in the manifest (default: the running command line).
    """

    def __init__(self, path, names: Iterable[str] = (), command: Optional[str] = None):
        self.path = check_output_folder(path, names)
        self.command = command if command is not None else " ".join([os.path.basename(sys.argv[0] or "python")]
                                                                     + sys.argv[1:])
        self._files: Dict[str, Dict[str, Any]] = {}
        self._closed = False
        self._mode = _file_mode()
        os.makedirs(self.path, exist_ok=True)
        manifest = os.path.join(self.path, MANIFEST)
        if os.path.lexists(manifest):  # the folder is incomplete from now on until the new manifest
            os.remove(manifest)
            _fsync_dir(self.path)
        for entry in os.listdir(self.path):  # temporary files of a killed earlier run
            if _PART_RE.match(entry) and os.path.isfile(os.path.join(self.path, entry)):
                try:
                    os.remove(os.path.join(self.path, entry))
                except OSError:
                    pass

    # ------------------------------------------------------------------ writers
    def file_path(self, name: str) -> str:
        """The final path of output file `name`."""
        return os.path.join(self.path, _check_name(name))

    @property
    def files(self) -> Dict[str, str]:
        """name -> final path of every file written so far."""
        return {name: os.path.join(self.path, name) for name in self._files}

    def write_with(self, name: str, writer: Callable[[str], None]) -> str:
        """Call ``writer(tmp_path)`` to write the file, then move it onto `name` atomically.

        The writer gets a temporary path in the same folder ending in ``.part``, so name
        the format explicitly if it matters (``fig.savefig(tmp, format="png")``). On any
        exception (or KeyboardInterrupt) the temporary file is removed and the final name
        is left untouched. Returns the final path.
        """
        if self._closed:
            raise InputError(f"results folder {self.path!r} is closed (its manifest is written)")
        if _check_name(name) == MANIFEST:
            raise InputError(f"{MANIFEST!r} is written by the results folder itself")
        final = os.path.join(self.path, name)
        self._commit(name, final, writer)
        return final

    def _commit(self, name: str, final: str, writer: Callable[[str], None]) -> None:
        size, sha256 = write_atomic(final, writer, mode=self._mode)
        self._files[name] = {"name": name, "bytes": size, "sha256": sha256}

    def write_bytes(self, name: str, data: bytes) -> str:
        def writer(tmp):
            with open(tmp, "wb") as fh:
                fh.write(data)
        return self.write_with(name, writer)

    def write_text(self, name: str, text: str, encoding: str = "utf-8") -> str:
        return self.write_bytes(name, text.encode(encoding))

    def write_json(self, name: str, doc: Any, indent: int = 2) -> str:
        return self.write_text(name, json.dumps(doc, indent=indent, ensure_ascii=False) + "\n")

    def write_csv(self, name: str, header: Sequence[str], table, fmt: str = "{:.10g}") -> str:
        """A CSV file with one header row and the rows of the 2-D array `table` (numbers formatted by `fmt`)."""
        table = np.asarray(table, dtype=float)
        if table.ndim != 2 or table.shape[1] != len(header):
            raise InputError(f"CSV {name!r}: table of shape {table.shape} does not match {len(header)} header columns")
        buf = io.StringIO(newline="")
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(list(header))
        w.writerows([[fmt.format(v) for v in row] for row in table])
        return self.write_text(name, buf.getvalue())

    def write_figure(self, name: str, fig, **savefig_kwargs) -> str:
        """Save a matplotlib figure; the format is taken from `name`'s extension unless given."""
        fmt = savefig_kwargs.pop("format", None) or os.path.splitext(name)[1].lstrip(".") or "png"
        return self.write_with(name, lambda tmp: fig.savefig(tmp, format=fmt, **savefig_kwargs))

    # ------------------------------------------------------------------ manifest
    def close(self, status: str = "complete") -> str:
        """Write ``manifest.json`` (atomically, last) and return its path; no writes after this."""
        if self._closed:
            raise InputError(f"results folder {self.path!r} is already closed")
        try:
            from . import __version__ as version
        except ImportError:  # pragma: no cover - the extension always carries the version
            version = None
        doc = {
            "format": MANIFEST_FORMAT,
            "status": status,
            "myoscale_version": version,
            "created_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "command": self.command,
            "files": [self._files[n] for n in sorted(self._files)],
        }
        data = (json.dumps(doc, indent=2) + "\n").encode()
        final = os.path.join(self.path, MANIFEST)

        def writer(tmp):
            with open(tmp, "wb") as fh:
                fh.write(data)
        self._commit(MANIFEST, final, writer)
        del self._files[MANIFEST]
        _fsync_dir(self.path)
        self._closed = True
        return final


def verify_folder(path) -> List[str]:
    """Problems with a results folder's manifest ([] if it is complete and every file matches).

    A folder without a manifest is reported as incomplete.
    """
    manifest = os.path.join(os.fspath(path), MANIFEST)
    if not os.path.isfile(manifest):
        return [f"no {MANIFEST}: the folder is incomplete"]
    with open(manifest, "rb") as fh:
        doc = json.load(fh)
    problems = []
    for rec in doc.get("files", []):
        p = os.path.join(os.fspath(path), rec["name"])
        if not os.path.isfile(p):
            problems.append(f"{rec['name']}: missing")
            continue
        with open(p, "rb") as fh:
            data = fh.read()
        if len(data) != rec["bytes"] or hashlib.sha256(data).hexdigest() != rec["sha256"]:
            problems.append(f"{rec['name']}: size or checksum differs from the manifest")
    return problems
