"""Per-module HMAC keys: from a key file or the environment, never from the repository.

Lookup order for module ``m`` (:func:`load_key`):

1. an explicit key file path (``key_file=``);
2. ``BOLAS_KEY_<m>``: the key as hex (e.g. ``BOLAS_KEY_1=9f3a...``);
3. ``BOLAS_KEY_FILE_<m>``: a key file path;
4. ``BOLAS_KEY_DIR``: a folder holding ``module_<m>.key`` (as ``bolas ground keygen``
   writes it).

A key file holds the key as hex text (one line, 32 bytes = 64 hex digits from
:func:`generate_key`). Key files must be readable only by their owner (mode 0600 or
stricter, like ssh keys) and must not lie inside a git working tree.
"""

from __future__ import annotations

import os
import secrets
import stat
from collections.abc import Mapping
from pathlib import Path

from drivers.ccsds.auth import check_key_strength

KEY_LEN = 32


def generate_key() -> bytes:
    """A fresh 32-byte key from the OS CSPRNG."""
    return secrets.token_bytes(KEY_LEN)


def parse_key_hex(text: str, source: str) -> bytes:
    """Key bytes from hex text; ``ValueError`` naming ``source`` if invalid or weak
    (``drivers.ccsds.auth.check_key_strength``: < 32 B, all-zero, repeated bytes)."""
    cleaned = text.strip()
    try:
        key = bytes.fromhex(cleaned)
    except ValueError:
        raise ValueError(f"{source}: key is not hex") from None
    return check_key_strength(key, source)


def _inside_git_tree(path: Path) -> Path | None:
    for parent in path.resolve().parents:
        if (parent / ".git").exists():
            return parent
    return None


def read_key_file(path: str | os.PathLike[str]) -> bytes:
    """Read one key file (checks owner-only permissions and that it is outside git)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"key file {str(p)!r} does not exist")
    repo = _inside_git_tree(p)
    if repo is not None:
        raise ValueError(f"key file {str(p)!r} is inside the git working tree {str(repo)!r}")
    mode = stat.S_IMODE(p.stat().st_mode)
    if mode & 0o077:
        raise ValueError(f"key file {str(p)!r} has mode {mode:o}; expected 600 (owner only)")
    return parse_key_hex(p.read_text(), f"key file {str(p)!r}")


def key_file_name(module: int) -> str:
    return f"module_{module}.key"


def load_key(
    module: int,
    *,
    key_file: str | os.PathLike[str] | None = None,
    env: Mapping[str, str] | None = None,
) -> bytes:
    """The HMAC key of ``module`` (lookup order in the module docstring)."""
    env = os.environ if env is None else env
    if key_file is not None:
        return read_key_file(key_file)
    if f"BOLAS_KEY_{module}" in env:
        return parse_key_hex(env[f"BOLAS_KEY_{module}"], f"BOLAS_KEY_{module}")
    if f"BOLAS_KEY_FILE_{module}" in env:
        return read_key_file(env[f"BOLAS_KEY_FILE_{module}"])
    if "BOLAS_KEY_DIR" in env:
        return read_key_file(Path(env["BOLAS_KEY_DIR"]) / key_file_name(module))
    raise ValueError(
        f"no key for module {module}: set BOLAS_KEY_{module} (hex), BOLAS_KEY_FILE_{module} "
        f"or BOLAS_KEY_DIR, or pass a key file"
    )


def write_key_file(path: str | os.PathLike[str], key: bytes, *, overwrite: bool = False) -> Path:
    """Write ``key`` as hex to ``path``, mode 0600 from its creation (never world-readable),
    atomically: a temporary file in the same folder is written and fsynced, then linked
    into place (``overwrite=False``: refused if ``path`` exists) or renamed over it
    (``overwrite=True``), and the folder is fsynced — a crash leaves the old file or the
    new one, never a partial key."""
    p = Path(path)
    repo = _inside_git_tree(p)
    if repo is not None:
        raise ValueError(f"refusing to write a key inside the git working tree {str(repo)!r}")
    if p.exists() and not overwrite:
        raise ValueError(f"key file {str(p)!r} exists; pass --force to replace it")
    tmp = p.with_name(f".{p.name}.{secrets.token_hex(4)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(key.hex() + "\n")
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o600)
        if overwrite:
            os.replace(tmp, p)
        else:
            try:
                os.link(tmp, p)  # atomic and never clobbers a file that appeared meanwhile
            except FileExistsError:
                msg = f"key file {str(p)!r} exists; pass --force to replace it"
                raise ValueError(msg) from None
    finally:
        tmp.unlink(missing_ok=True)
    _fsync_folder(p.parent)
    return p


def _fsync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def key_file_path(
    module: int,
    *,
    key_file: str | os.PathLike[str] | None = None,
    env: Mapping[str, str] | None = None,
) -> Path:
    """The key file :func:`load_key` reads for ``module`` (same lookup order); ValueError
    when the key comes from ``BOLAS_KEY_<m>`` (no file to replace) or from nowhere."""
    env = os.environ if env is None else env
    if key_file is not None:
        return Path(key_file)
    if f"BOLAS_KEY_{module}" in env:
        raise ValueError(
            f"BOLAS_KEY_{module}: the key comes from the environment, not a file; "
            f"pass --key-file PATH (or set BOLAS_KEY_FILE_{module} / BOLAS_KEY_DIR) to install "
            "the new key, and update the environment yourself"
        )
    if f"BOLAS_KEY_FILE_{module}" in env:
        return Path(env[f"BOLAS_KEY_FILE_{module}"])
    if "BOLAS_KEY_DIR" in env:
        return Path(env["BOLAS_KEY_DIR"]) / key_file_name(module)
    raise ValueError(
        f"no key file for module {module}: pass --key-file PATH or set BOLAS_KEY_FILE_{module} "
        "or BOLAS_KEY_DIR"
    )
