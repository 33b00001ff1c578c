"""What a plug-in may use of the core besides the names of :mod:`beliefplan`.

A domain, a sensor package or a command registered through the entry-point
groups ``beliefplan.domains`` and ``beliefplan.commands`` needs a few of the
helpers the core's own command line and figures use: progress lines on
stderr for long work, atomic writes of files and figures, strict JSON, and the
argument types and errors of the command line.  They are defined where the
core uses them; this module is their public home, so that a plug-in imports
only documented names (``tests/test_plugin_imports.py`` holds ``domains/``
and ``sensors/`` to it).

Progress (:mod:`beliefplan.progress`)
    :func:`report` prints one line on stderr; :func:`quiet` switches the
    lines off where stdout must be machine-read (``--json``).
Files and figures (:mod:`beliefplan.plotting`)
    :func:`write_atomically` writes through a temporary file and a rename,
    so nothing half-written is left; :func:`save_figure` does it for a
    Matplotlib figure.
JSON (:mod:`beliefplan.jsonsafe`)
    :func:`dumps`: strict JSON, non-finite numbers by the library's convention.
Command line (:mod:`beliefplan.cli`)
    :class:`UsageError` (a bad argument: one line, exit 2),
    :func:`parse_param` (``KEY=VALUE``), :func:`check_plot_path`, and the
    argument types :func:`positive_int` and :func:`nonneg_int`.
Paths (:mod:`beliefplan.files`)
    :func:`check_input_file` and :func:`read_input_bytes` (a regular file of
    bounded size: no device, no pipe), :func:`check_output_file` and
    :func:`check_output_folder` (not empty, the right kind, a folder that takes
    a new file), checked before any work; :class:`OutputError`, what they raise.
"""

from __future__ import annotations

from .cli import UsageError, check_plot_path, nonneg_int, parse_param, positive_int
from .errors import OutputError
from .files import check_input_file, check_output_file, check_output_folder, read_input_bytes
from .jsonsafe import dumps
from .plotting import save_figure, write_atomically
from .progress import quiet, report

__all__ = [
    "report",
    "quiet",
    "write_atomically",
    "save_figure",
    "dumps",
    "UsageError",
    "parse_param",
    "check_plot_path",
    "positive_int",
    "nonneg_int",
    "check_input_file",
    "read_input_bytes",
    "check_output_file",
    "check_output_folder",
    "OutputError",
]
