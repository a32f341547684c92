"""The key shared by the two processes of a real-time test, for the messages' HMAC-SHA256 tags.

The key comes from a key file or from the ``STST_KEY`` environment variable,
never from the command line (visible to every user in the process list) or
from the test configuration (copied into results and reports).

Format, in the file and in ``STST_KEY`` alike: **hex text**, at least 32 hex
digits (16 bytes); :func:`generate_key` writes 64 hex digits (32 random bytes)
and a newline. Whitespace anywhere is ignored. A file of raw bytes is refused
(it would not be hex), so a key can be read, copied and compared by eye.

No message of this module shows a key or any part of it.

Examples
--------
>>> key = load_key(env={"STST_KEY": "00112233445566778899aabbccddeeff"})
>>> len(key)
16
>>> load_key(env={"STST_KEY": "0011"})
Traceback (most recent call last):
...
stst.errors.ParameterError: STST_KEY: expected at least 32 hex digits (16 bytes), got 4 hex digits
"""

from __future__ import annotations

import os
import re
import secrets
import stat
import tempfile
import warnings
from collections.abc import Mapping
from pathlib import Path

from stst.errors import Described, ParameterError

__all__ = ["KEY_ENV", "MIN_KEY_BYTES", "check_key", "load_key", "generate_key"]

KEY_ENV = "STST_KEY"
"""The environment variable that holds the key as hex text."""

MIN_KEY_BYTES = 16
"""The shortest key accepted [bytes]."""

_HEX = re.compile(r"[0-9a-fA-F]*")


def check_key(name: str, key: object) -> bytes:
    """Return ``key`` as bytes if it is a bytes-like key of at least 16 bytes, else raise.

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    key : bytes-like
        The key.

    Returns
    -------
    bytes

    Examples
    --------
    >>> check_key("key", bytes(32)) == bytes(32)
    True
    >>> check_key("key", "secret")
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: key: expected bytes, got str
    """
    if not isinstance(key, bytes | bytearray | memoryview):
        raise ParameterError(name, "bytes", Described(type(key).__name__))
    key = bytes(key)
    if len(key) < MIN_KEY_BYTES:
        raise ParameterError(name, f"at least {MIN_KEY_BYTES} bytes", Described(f"{len(key)} bytes"))
    return key


def _from_hex(name: str, text: str) -> bytes:
    digits = "".join(text.split())
    if not digits:
        raise ParameterError(name, "a hex key", Described("nothing (empty)"))
    if not _HEX.fullmatch(digits) or len(digits) % 2:
        raise ParameterError(name, "hex text (an even number of digits 0-9, a-f)", Described("non-hex text"))
    if len(digits) < 2 * MIN_KEY_BYTES:
        expected = f"at least {2 * MIN_KEY_BYTES} hex digits ({MIN_KEY_BYTES} bytes)"
        raise ParameterError(name, expected, Described(f"{len(digits)} hex digits"))
    return bytes.fromhex(digits)


MAX_KEY_FILE_BYTES = 4096
"""A longer key file is refused before it is read (a key is 64 hex digits)."""


def _check_private(path: Path, mode: int, allow_readable: bool) -> None:
    if os.name != "posix" or not mode & (stat.S_IRWXG | stat.S_IRWXO):
        return
    if not allow_readable:
        expected = (
            f"a key file only its owner may access (chmod 600 {path}; "
            "--allow-readable-key, or allow_readable=True, uses it anyway)"
        )
        raise ParameterError("key_file", expected, Described(f"{path} (mode {stat.filemode(mode)})"))
    warnings.warn(
        f"key file {path} is accessible by group or others (mode {stat.filemode(mode)}); "
        f"restrict it with: chmod 600 {path}",
        UserWarning,
        stacklevel=3,
    )


def load_key(
    key_file: str | Path | None = None, env: Mapping[str, str] = os.environ, *, allow_readable: bool = False
) -> bytes:
    """The shared key from ``key_file`` if given, else from the ``STST_KEY`` environment variable.

    Parameters
    ----------
    key_file : str or Path, optional
        A file holding the key as hex text (see the module docstring): a regular
        file of at most :data:`MAX_KEY_FILE_BYTES`, which only its owner may access.
    env : mapping
        The environment (default :data:`os.environ`), read when ``key_file`` is None.
    allow_readable : bool
        Use a key file that group or others may access, with a warning (:class:`UserWarning`).

    Returns
    -------
    bytes
        The key, at least 16 bytes.

    Raises
    ------
    ParameterError
        Neither a file nor the variable; a missing or unreadable file; empty,
        non-hex or too short text. The message names ``key_file`` or
        ``STST_KEY`` and never shows the key.

    Examples
    --------
    >>> load_key(env={"STST_KEY": "ab" * 32}) == bytes([0xAB]) * 32
    True
    >>> load_key(env={})
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: key_file: expected a key file, or the key as hex text in the environment variable STST_KEY, got neither
    """
    if key_file is None:
        if KEY_ENV not in env:
            expected = f"a key file, or the key as hex text in the environment variable {KEY_ENV}"
            raise ParameterError("key_file", expected, Described("neither"))
        return _from_hex(KEY_ENV, env[KEY_ENV])
    path = Path(key_file)
    try:
        status = path.stat()  # never blocks: a FIFO or a device is refused before it is opened
        if not stat.S_ISREG(status.st_mode):
            raise ParameterError("key_file", "a regular file", Described(f"{path} (not a regular file)"))
        if status.st_size > MAX_KEY_FILE_BYTES:
            expected = f"a key file of at most {MAX_KEY_FILE_BYTES} bytes (64 hex digits)"
            raise ParameterError("key_file", expected, Described(f"{path} ({status.st_size} bytes)"))
        with path.open("rb") as handle:
            data = handle.read(MAX_KEY_FILE_BYTES + 1)
    except OSError as error:
        raise ParameterError(
            "key_file", "a readable key file", Described(f"{path} ({error.strerror})")
        ) from None
    _check_private(path, status.st_mode, allow_readable)
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError:
        raise ParameterError("key_file", "hex text", Described("binary data")) from None
    return _from_hex("key_file", text)


def generate_key(path: str | Path) -> Path:
    """Write a new random 32-byte key to ``path`` as 64 hex digits, readable by its owner only.

    The file appears whole or not at all: the key is written to a temporary
    file (mode 0600) in the same folder, which is then linked to ``path``; the
    link fails, and nothing is overwritten, if ``path`` exists, even when it is
    created at the same moment by another process.

    Parameters
    ----------
    path : str or Path
        The key file to create; its folder must exist.

    Returns
    -------
    Path

    Examples
    --------
    >>> import tempfile
    >>> folder = tempfile.mkdtemp()
    >>> path = generate_key(Path(folder) / "stst.key")
    >>> len(load_key(path)), oct(path.stat().st_mode & 0o777)
    (32, '0o600')
    >>> generate_key(path)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: path: expected a path where no file exists, got .../stst.key
    """
    path = Path(path)
    if path.exists():
        raise ParameterError("path", "a path where no file exists", Described(str(path)))
    if not path.parent.is_dir():
        raise ParameterError(
            "path", "a file in an existing folder", Described(f"{path} (no folder {path.parent})")
        )
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w", encoding="ascii") as stream:
            stream.write(secrets.token_bytes(32).hex() + "\n")
            stream.flush()
            os.fsync(stream.fileno())
        os.link(temporary, path)
    except FileExistsError:
        raise ParameterError("path", "a path where no file exists", Described(str(path))) from None
    finally:
        os.unlink(temporary)
    return path
