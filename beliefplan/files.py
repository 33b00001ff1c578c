"""Checks of the files a command reads and writes, made before any work starts.

Every command of the CLI (and the plug-ins, through :mod:`beliefplan.plugins`)
checks its paths with these helpers, so that the same bad path gets the same
one-line message everywhere:

* :func:`check_input_file`: an input must be an existing *regular* file of
  at most ``max_bytes`` (a device such as ``/dev/zero`` would be read without
  end, a named pipe would block until a writer comes); :func:`read_input_bytes`
  reads one, checked;
* :func:`check_output_file` and :func:`check_output_folder`: an output path
  must not be empty, must be of the right kind, and its folder must exist and
  take a new file (tried by creating and removing one, since the file
  permission bits do not tell for ``root`` or for ``/proc``);
* :func:`write_error`: the error for a write that fails later anyway (a full
  disk), naming the user's path and the system's reason, never the name of a
  temporary file.

>>> check_output_file("--out", "")
Traceback (most recent call last):
...
beliefplan.errors.OutputError: --out '': empty path; expected a file name
"""

from __future__ import annotations

import os
import stat
import tempfile

from .errors import OutputError, ParseError

__all__ = ["check_input_file", "read_input_bytes", "check_output_file", "check_output_folder",
           "write_error", "MAX_INPUT_BYTES"]

#: The default largest input file read (a plan, a rules file, a sweep's rows may be large).
MAX_INPUT_BYTES = 1 << 30


def check_input_file(path: str | os.PathLike[str], *, what: str,
                     max_bytes: int | None = MAX_INPUT_BYTES) -> str:
    """``path`` as a string, after checking that it is a regular file of at most ``max_bytes``.

    Nothing is opened: a named pipe is refused without blocking.  ``max_bytes=None``
    leaves the size to the caller (which reads at most its own limit).

    Raises
    ------
    ParseError
        Naming the file: missing, a folder, not a regular file (a device, a
        pipe, a socket), or larger than ``max_bytes``.  ``what`` names the
        expected content (``"scenario"``).
    """
    p = os.fspath(path)
    if not isinstance(p, str) or not p:
        raise ParseError(f"empty path; expected a {what} file", path=repr(p))
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise ParseError(f"no such {what} file", path=p) from None
    except OSError as exc:
        raise ParseError(f"cannot read the {what} file: {exc.strerror or exc}", path=p) from None
    if stat.S_ISDIR(st.st_mode):
        raise ParseError(f"is a folder, not a {what} file", path=p)
    if not stat.S_ISREG(st.st_mode):
        kind = ("a named pipe" if stat.S_ISFIFO(st.st_mode) else "a device" if
                stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
        raise ParseError(f"is {kind}, not a {what} file; expected a regular file", path=p)
    if max_bytes is not None and st.st_size > max_bytes:
        raise ParseError(f"the {what} file is {st.st_size:,} bytes; at most {max_bytes:,} are read", path=p)
    return p


def read_input_bytes(path: str | os.PathLike[str], *, what: str, max_bytes: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of the input file ``path``, checked by :func:`check_input_file` (at most ``max_bytes``)."""
    p = check_input_file(path, what=what, max_bytes=max_bytes)
    try:
        with open(p, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise ParseError(f"cannot read the {what} file: {exc.strerror or exc}", path=p) from None
    if len(data) > max_bytes:  # it grew since the check
        raise ParseError(f"the {what} file is larger than {max_bytes:,} bytes", path=p)
    return data


def _probe_folder(flag: str, path: str, folder: str) -> None:
    """Refuse ``folder`` if a new file cannot be created in it (tried, then removed)."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".beliefplan-probe-", dir=folder)
    except OSError as exc:
        raise OutputError(f"{flag} {path!r}: cannot create a file in the folder {folder!r} "
                          f"({exc.strerror or 'not writable'})") from None
    os.close(fd)
    os.unlink(tmp)


def check_output_file(flag: str, path: str | os.PathLike[str] | None) -> None:
    """Refuse an output file path before any work: empty, a folder, a missing or unwritable folder.

    ``None`` (the option not given) passes.  An existing file is replaced by
    the atomic write later; a device or a pipe given as an output is refused.

    Raises
    ------
    OutputError
        One line naming ``flag`` and the path.
    """
    if path is None:
        return
    p = os.fspath(path)
    if not p:
        raise OutputError(f"{flag} '': empty path; expected a file name")
    if os.path.isdir(p):
        raise OutputError(f"{flag} {p!r} is a folder; expected a file name")
    if os.path.exists(p) and not os.path.isfile(p):
        raise OutputError(f"{flag} {p!r} is not a regular file (a device or a pipe); expected a file name")
    folder = os.path.dirname(os.path.abspath(p))
    if not os.path.isdir(folder):
        raise OutputError(f"{flag} {p!r}: folder {folder!r} does not exist")
    _probe_folder(flag, p, folder)


def check_output_folder(flag: str, path: str | os.PathLike[str] | None) -> None:
    """Refuse an output folder before any work: empty, an existing file, a missing or unwritable parent.

    Raises
    ------
    OutputError
        One line naming ``flag`` and the path.
    """
    if path is None:
        return
    p = os.fspath(path)
    if not p:
        raise OutputError(f"{flag} '': empty path; expected a folder")
    if os.path.exists(p) and not os.path.isdir(p):
        raise OutputError(f"{flag} {p!r} is a file; expected a folder (new, or one to add to)")
    absolute = os.path.abspath(p)
    parent = os.path.dirname(absolute)
    if not os.path.isdir(absolute) and not os.path.isdir(parent):
        raise OutputError(f"{flag} {p!r}: folder {parent!r} does not exist")
    _probe_folder(flag, p, absolute if os.path.isdir(absolute) else parent)


def write_error(path: str | os.PathLike[str], exc: OSError) -> OutputError:
    """The error of a failed write of ``path``, naming it (not a temporary file) and the reason."""
    return OutputError(f"cannot write {os.fspath(path)!r}: {exc.strerror or exc}")
