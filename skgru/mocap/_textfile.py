"""Reading motion text files, with errors that name the file and the line."""

import os

__all__ = ["FileFormatError", "LineError", "read_lines", "located"]


class FileFormatError(ValueError):
    """A malformed file: the message starts with ``"<path>, line <n>: "``."""

    def __init__(self, path, line, message):
        self.path = os.fspath(path)
        self.line = int(line)
        self.reason = message
        super().__init__(f"{self.path}, line {self.line}: {message}")


def located(line, message):
    """An error at ``line`` of a file that the reader names later."""
    return LineError(line, message)


class LineError(ValueError):
    """An error found by a parser that knows the line but not the file."""

    def __init__(self, line, message):
        self.line = int(line)
        self.reason = message
        super().__init__(f"line {self.line}: {message}")

    def in_file(self, path):
        return FileFormatError(path, self.line, self.reason)


def read_lines(path, what):
    """The lines of a UTF-8 text file (a byte-order mark is allowed).

    Parameters
    ----------
    path : str or os.PathLike
    what : str
        What the file should be ("a BVH file"), for the messages.

    Returns
    -------
    lines : list of str
        Without their line endings.
    """
    path = os.fspath(path)
    if os.path.isdir(path):
        raise IsADirectoryError(f"{path} is a folder, not {what}")
    with open(path, "rb") as f:
        data = f.read()
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise FileFormatError(
            path, line, f"byte 0x{data[exc.start]:02x} is not UTF-8 text; is this {what}?"
        ) from None
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise FileFormatError(path, line, f"a NUL character; is this {what}?")
    # Only line feeds end lines (as editors count them): str.splitlines would
    # also split at form feeds and other separators and shift the numbers.
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return lines
