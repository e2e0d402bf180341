"""Reading a user's TOML file: one place for the error messages."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from aerolab.errors import InputError


def read_toml(path: str | Path) -> dict[str, Any]:
    """The parsed TOML file ``path``.

    Raises
    ------
    InputError
        If the file cannot be read or is not valid (UTF-8) TOML; the message names the file.
    """
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None
