"""Key files and link-state files: the file-system edge of the (pure) link layer.

A key file is JSON ``{"vbc_link_key": 1, "sender": ID, "key": HEX}`` written with mode 0600;
the secret is never printed or logged. A link-state file is JSON holding, per sender id, the
receiver's :class:`~vbc_core.link.ReceiverState` (per ``sender@channel`` for the other
channels of a decoder that speaks on several) and the sender's next counter; it is
replaced atomically (a temporary file in the same folder, fsync, ``os.replace``) so that a
crash leaves the old state or the new one, never a torn one.
"""

from __future__ import annotations

import json
import os
import secrets
import tempfile
from pathlib import Path
from typing import Any

from .link import LinkError, LinkKey, ReceiverState

KEY_BYTES = 32


def keygen(path: str | Path, sender: str, force: bool = False) -> LinkKey:
    """A new random secret for ``sender``, written to ``path`` (see :func:`write_key`)."""
    return write_key(path, LinkKey(secrets.token_bytes(KEY_BYTES), sender), force=force)


def write_key(path: str | Path, key: LinkKey, force: bool = False) -> LinkKey:
    """Write ``key`` as a key file (mode 0600); an existing file is kept unless ``force``.

    Returns ``key``. The file is created with mode 0600 so that the secret is never readable by
    others, not even for a moment."""
    p = Path(path)
    flags = os.O_WRONLY | os.O_CREAT | (os.O_TRUNC if force else os.O_EXCL)
    try:
        fd = os.open(p, flags, 0o600)
    except FileExistsError:
        raise LinkError(f"{p} exists (give --force to replace it)") from None
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        os.fchmod(f.fileno(), 0o600)
        json.dump({"vbc_link_key": 1, "sender": key.sender, "key": key.secret.hex()}, f)
        f.write("\n")
    return key


def read_key(path: str | Path) -> LinkKey:
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
        if not isinstance(data, dict) or data.get("vbc_link_key") != 1:
            raise ValueError
        return LinkKey(bytes.fromhex(data["key"]), str(data["sender"]))
    except OSError as exc:
        raise LinkError(f"cannot read key file {p}: {exc.strerror or exc}") from None
    except (ValueError, KeyError, TypeError, UnicodeDecodeError):
        raise LinkError(f"{p} is not a vbc key file (make one with `vbc keygen`)") from None


class LinkState:
    """A link-state file's contents; ``save`` writes it atomically."""

    def __init__(self, path: str | Path | None):
        self.path = Path(path) if path else None
        self.data: dict[str, Any] = {"vbc_link_state": 1, "receivers": {}, "senders": {}}
        if self.path is not None and self.path.exists():
            try:
                data = json.loads(self.path.read_text(encoding="utf-8"))
                if not isinstance(data, dict) or data.get("vbc_link_state") != 1:
                    raise ValueError
            except (OSError, ValueError, UnicodeDecodeError):
                raise LinkError(f"{self.path} is not a vbc link-state file") from None
            data.setdefault("receivers", {})
            data.setdefault("senders", {})
            self.data = data

    def receiver(self, slot: str, fallback: str | None = None) -> ReceiverState:
        """The receiver's state kept under ``slot`` (a sender id, or ``sender@channel``);
        a slot not yet written starts from ``fallback``'s (a file written before channels had
        their own slots kept every channel under the sender id)."""
        rows = self.data["receivers"]
        return ReceiverState.from_json(rows.get(slot, rows.get(fallback or slot, {})))

    def set_receiver(self, sender: str, state: ReceiverState) -> None:
        self.data["receivers"][sender] = state.to_json()

    def next_counter(self, sender: str) -> int:
        return int(self.data["senders"].get(sender, {}).get("next_counter", 1))

    def set_next_counter(self, sender: str, counter: int) -> None:
        self.data["senders"].setdefault(sender, {})["next_counter"] = counter

    def acked(self, sender: str) -> int:
        """The highest counter this sender read an ACK for (0: none yet)."""
        return int(self.data["senders"].get(sender, {}).get("acked", 0))

    def set_acked(self, sender: str, counter: int) -> None:
        self.data["senders"].setdefault(sender, {})["acked"] = counter

    def save(self) -> None:
        if self.path is None:
            return
        folder = self.path.parent if str(self.path.parent) else Path(".")
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", dir=folder)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(self.data, f, indent=1, sort_keys=True)
                f.write("\n")
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
