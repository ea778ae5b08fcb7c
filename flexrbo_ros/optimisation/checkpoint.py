"""Signed optimisation checkpoints: a pickle that only its author's processes will load.

A checkpoint pickles the whole pymoo algorithm (see :mod:`.driver`), and loading a
pickle runs whatever code it names. A checkpoint path can come from outside the
process (``--out`` of a shared folder, the ``output_dir`` of an Optimise goal sent by
any client on the DDS domain), so every checkpoint carries an HMAC-SHA256 of its bytes
under a per-user secret key, and a file whose signature does not verify is refused
before a byte of it is unpickled.

The key: the file named by ``FLEXRBO_CHECKPOINT_KEY``, else
``$XDG_CONFIG_HOME/flexrbo/checkpoint.key`` (``~/.config/...``): 32 random bytes,
created on the first save with mode 0600. Processes of the same user share it, so a run
checkpointed by the optimiser node resumes in ``flexrbo optimise`` and back. Delete it
and every earlier checkpoint becomes unreadable (start those runs afresh).
"""

from __future__ import annotations

import hashlib
import hmac
import io
import os
import pickle
import secrets
from pathlib import Path
from typing import Any

from flexrbo_ros.atomic import atomic_write_bytes

__all__ = ["CHECKPOINT_FORMAT", "CheckpointError", "key_path", "ensure_key", "save_checkpoint", "load_checkpoint"]

CHECKPOINT_FORMAT = 2  #: 2: signed (1 was a bare pickle)
_MAGIC = b"flexrbo-checkpoint hmac-sha256\n"
_MAC_BYTES = hashlib.sha256().digest_size


class CheckpointError(ValueError):
    """A checkpoint that cannot be resumed: unreadable, unsigned, damaged, or of another run."""


def key_path() -> Path:
    """Where the signing key lives (see the module docstring)."""
    explicit = os.environ.get("FLEXRBO_CHECKPOINT_KEY")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    return Path(base) / "flexrbo" / "checkpoint.key"


def _key(create: bool) -> bytes | None:
    """The signing key (made, if ``create``, when there is none); CheckpointError (one
    line, naming the key file) when it cannot be read or made, or is not private."""
    path = key_path()
    try:
        return _read_key(path)
    except FileNotFoundError:
        if not create:
            return None
    except OSError as exc:
        raise CheckpointError(f"cannot read the checkpoint key {path} (FLEXRBO_CHECKPOINT_KEY): "
                              f"{exc.strerror or exc}") from None
    try:
        path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        # written whole under a temporary name, then linked into place: a process that
        # finds the key finds all of it, and of two made at once one wins for both
        tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(secrets.token_bytes(32))
                f.flush()
                os.fsync(f.fileno())
            try:
                os.link(tmp, path)
            except FileExistsError:  # another process made it first: use that one
                pass
        finally:
            tmp.unlink(missing_ok=True)
        return _read_key(path)
    except OSError as exc:
        raise CheckpointError(f"cannot make the checkpoint key {path} (FLEXRBO_CHECKPOINT_KEY): "
                              f"{exc.strerror or exc}") from None


def ensure_key() -> None:
    """Make (or check) the signing key now: a run that will checkpoint fails before its
    first generation, not after it, when the key cannot be made or read."""
    _key(create=True)


def _read_key(path: Path) -> bytes:
    with open(path, "rb") as f:
        st = os.fstat(f.fileno())
        key = f.read()
    if hasattr(os, "getuid") and (st.st_uid != os.getuid() or st.st_mode & 0o077):
        raise CheckpointError(f"checkpoint key {path} must be yours and private (chmod 600): a key others can read "
                              f"lets them forge checkpoints that this user's processes would load")
    if len(key) < 16:
        raise CheckpointError(f"checkpoint key {path} is too short ({len(key)} bytes); delete it to make a new one "
                              f"(checkpoints signed with it can then no longer be resumed)")
    return key


class _Pickler(pickle.Pickler):
    def __init__(self, f, problem):
        super().__init__(f, protocol=pickle.HIGHEST_PROTOCOL)
        self._problem = problem

    def persistent_id(self, o):
        return "problem" if o is self._problem else None


class _Unpickler(pickle.Unpickler):
    def __init__(self, f, problem):
        super().__init__(f)
        self._problem = problem

    def persistent_load(self, pid):
        if pid != "problem":
            raise pickle.UnpicklingError(f"unknown persistent id {pid!r}")
        return self._problem


def save_checkpoint(path: str | os.PathLike, state: dict, problem: Any) -> None:
    """Pickle ``state`` (``problem`` left out, reattached on load), sign it and write it
    atomically to ``path``."""
    buf = io.BytesIO()
    _Pickler(buf, problem).dump(state)
    payload = buf.getvalue()
    mac = hmac.new(_key(create=True), payload, hashlib.sha256).digest()
    atomic_write_bytes(Path(path), _MAGIC + mac + payload, mode=0o600)  # a signed pickle is the user's alone


def load_checkpoint(path: str | os.PathLike, problem: Any) -> dict:
    """The state saved by :func:`save_checkpoint`, ``problem`` reattached; CheckpointError
    (one line) for a file that is not a checkpoint, is damaged, or was not signed with
    this user's key (then nothing of it is unpickled)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise CheckpointError(f"cannot read checkpoint {path}: {exc.strerror or exc}") from None
    if not data.startswith(_MAGIC) or len(data) < len(_MAGIC) + _MAC_BYTES:
        raise CheckpointError(f"{path} is not a flexrbo optimisation checkpoint (format {CHECKPOINT_FORMAT}, signed); "
                         f"start the run afresh")
    mac, payload = data[len(_MAGIC):len(_MAGIC) + _MAC_BYTES], data[len(_MAGIC) + _MAC_BYTES:]
    key = _key(create=False)
    if key is None or not hmac.compare_digest(mac, hmac.new(key, payload, hashlib.sha256).digest()):
        raise CheckpointError(f"checkpoint {path} was not signed with this user's key ({key_path()}), or it was altered: "
                         f"refused unread (loading a pickle runs code); start the run afresh")
    try:
        state = _Unpickler(io.BytesIO(payload), problem).load()
    except Exception as exc:  # a signed file of another version fails in many ways inside pickle
        raise CheckpointError(f"cannot read checkpoint {path}: {type(exc).__name__}: {exc}") from None
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path} is not a flexrbo optimisation checkpoint (format {CHECKPOINT_FORMAT})")
    return state
