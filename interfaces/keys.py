"""Uplink key loading and fingerprints (the key itself is never logged or stored in a run).

``load_uplink_key(env_var="EPG_UPLINK_KEY", key_file=None)``:

1. if the environment variable is set, its value is the key in hex (at least 16 bytes);
2. otherwise the key file: ``key_file`` or ``~/.config/epg/uplink.key``. The file holds
   the key in hex (one line). If the default file does not exist it is created with 32
   random bytes (``os.urandom``), directory mode 0700, file mode 0600. A key file that
   group or others can read is refused, like ssh does.

``key_fingerprint(key)`` = first 16 bytes of HMAC-SHA256(key, b"epg-key-fingerprint"), hex:
the run manifest stores it (with the key id) so that a replay, given the key through the
environment or a key file, can check it holds the key of the recording before it
re-verifies the logged frames. The fingerprint does not reveal the key.
"""
from __future__ import annotations

import hashlib
import hmac
import os
import stat
import tempfile
from pathlib import Path

DEFAULT_ENV_VAR = "EPG_UPLINK_KEY"
DEFAULT_KEY_FILE = Path("~/.config/epg/uplink.key")
MIN_KEY_BYTES = 16
_FINGERPRINT_LABEL = b"epg-key-fingerprint"

__all__ = ["load_uplink_key", "key_fingerprint", "check_key_fingerprint", "parse_key_hex"]


def key_fingerprint(key: bytes) -> str:
    """32 hex characters identifying ``key`` without revealing it."""
    return hmac.new(key, _FINGERPRINT_LABEL, hashlib.sha256).digest()[:16].hex()


def check_key_fingerprint(key: bytes, fingerprint: str) -> bool:
    """True if ``key`` has this fingerprint (constant-time comparison)."""
    return hmac.compare_digest(key_fingerprint(key), fingerprint.strip().lower())


def parse_key_hex(text: str, source: str) -> bytes:
    """Key bytes from hex text; the error names the source, never the value."""
    try:
        key = bytes.fromhex(text.strip())
    except ValueError:
        raise ValueError(f"uplink key from {source} is not valid hex") from None
    if len(key) < MIN_KEY_BYTES:
        raise ValueError(f"uplink key from {source} is shorter than {MIN_KEY_BYTES} bytes")
    return key


def _create_key_file(path: Path) -> None:
    """Create the key file atomically: processes starting together all end up with one key.

    The key is written to a private temporary file, then hard-linked into place, which
    fails if another process got there first (its key wins); a reader never sees a file
    that is half written.
    """
    path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".uplink-key-")  # mode 0600
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(os.urandom(32).hex() + "\n")
        try:
            os.link(tmp, path)
        except FileExistsError:
            pass
    finally:
        os.unlink(tmp)


def load_uplink_key(env_var: str = DEFAULT_ENV_VAR, key_file: str | os.PathLike | None = None) -> bytes:
    """The uplink key: environment variable (hex) first, else the key file (see module doc).

    Parameters
    ----------
    env_var : str
        Environment variable holding the key in hex.
    key_file : path, optional
        Key file; default ``~/.config/epg/uplink.key``, created if missing. An explicit
        key file that does not exist is an error (it is never created).
    """
    value = os.environ.get(env_var)
    if value:
        return parse_key_hex(value, f"${env_var}")
    create = key_file is None
    path = Path(key_file if key_file is not None else DEFAULT_KEY_FILE).expanduser()
    if not path.exists():
        if not create:
            raise FileNotFoundError(f"uplink key file {path} does not exist")
        _create_key_file(path)
    if not path.is_file():
        raise IsADirectoryError(f"uplink key file {path} is not a regular file")
    mode = stat.S_IMODE(path.stat().st_mode)
    if mode & 0o077:
        raise PermissionError(f"uplink key file {path} is accessible by group/others (mode {mode:o}); chmod 600 it")
    return parse_key_hex(path.read_text(), str(path))
