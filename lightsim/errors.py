"""Errors that reach the user: each names the file, the USD prim or the parameter at fault.

One family, :class:`InputError`, is what a user's input can cause; the CLI's ``main`` maps it
(and :class:`OutputExistsError`) to exit code 2 in one place. Anything else escaping a command
is a bug: ``main`` reports it in one line and exits 1 (``--debug`` shows the traceback).
"""

from __future__ import annotations

__all__ = ["InputError", "SceneError", "ParameterError", "OutputError", "OutputExistsError",
           "EXIT_BAD_INPUT"]

EXIT_BAD_INPUT = 2
"""Exit code of the CLI for invalid input (bad scene data, bad parameters)."""


class InputError(ValueError):
    """Invalid input: the message says what is wrong, where, and what to do about it.

    Parameters
    ----------
    message : str
        What is wrong and what to do about it.
    prim_path : str, optional
        USD prim path of the offending prim.
    file : str, optional
        File (layer, texture, reference, image, manifest) involved.
    parameter : str, optional
        Command-line option or session key involved (e.g. ``--spp``).
    """

    def __init__(self, message: str, prim_path: str | None = None, file: str | None = None,
                 parameter: str | None = None):
        self.prim_path = prim_path
        self.file = file
        self.parameter = parameter
        where = [w for w in (parameter, f"prim {prim_path}" if prim_path else None,
                             f"file {file}" if file else None) if w]
        super().__init__(f"{'; '.join(where)}: {message}" if where else message)


class SceneError(InputError):
    """Invalid scene data or command input (the historical name of :class:`InputError`)."""


class ParameterError(InputError):
    """A parameter outside its allowed range; the message gives the range."""

    def __init__(self, parameter: str, message: str):
        super().__init__(message, parameter=parameter)


class OutputError(InputError):
    """An output that cannot be written: a file where a folder is wanted, a read-only place, a
    folder another command is writing into."""


class OutputExistsError(FileExistsError):
    """An output file exists and ``force`` was not given."""
